"""The stick-slip demonstration on all seven packaged FMUs (run by `bash packaging/demo`).

Every FMU in target/fmu is simulated with fmpy.simulate_fmu in the same scenario, the one of the
FMUs' start values and DefaultExperiment (stated here once more, so that the demonstration does
not depend on them): speed drive (drive = speed), the motor side of the coupling turning at
omega_in = 2 rad/s against a resisting load F_load = -50 N, for 0.05 s, sampled every 1e-5 s,
every parameter at its default (the antibacklash nut's preload P = k_n delta_n = 1000 N holds
the main nut half on its flank).

Prints one summary line per model, writes out/demo_<Model>.csv (every output), out/demo.png (the
models compared) and out/demo_basic.png (the basic model in detail). A model whose simulation
fails is reported with the FMU's error message; the others still run, and the exit status is
then 1.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import fmpy  # noqa: E402
from fmpy.util import write_csv  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TABLE = tomllib.loads((ROOT / "crates" / "models" / "models.toml").read_text())
MODELS = [(m["identifier"], m["section"], m["title"]) for m in TABLE["model"]]

OMEGA_IN = 2.0  # rad/s
F_LOAD = -50.0  # N (resisting)
STOP_TIME = 0.05  # s
OUTPUT_INTERVAL = 1e-5  # s
ANTIBACKLASH = "LeadScrewAntibacklash"


def start_values(identifier: str) -> dict:
    return {"omega_in": OMEGA_IN, "F_load": F_LOAD}


def default(identifier: str, name: str) -> float:
    kind = next(m["kind"] for m in TABLE["model"] if m["identifier"] == identifier)
    for v in TABLE["variable"]:
        if v["name"] == name and (v["models"] == "all" or kind in v["models"]):
            return v["start"]
    raise KeyError(name)


class Log:
    """Collects the FMU's log messages (simulate_fmu(logger=...))."""

    def __init__(self):
        self.errors: list[str] = []

    def __call__(self, env, instance_name, status, category, message):
        if status >= 2:  # discard, error, fatal
            self.errors.append((message or b"").decode("utf-8", "replace"))


def stuck_time(t: np.ndarray, mode: np.ndarray) -> float:
    """Time with mode == 0 (stuck), counting each sampling interval by the mode at its start."""
    return float(np.sum(np.diff(t)[mode[:-1] == 0]))


def summarize(identifier: str, r) -> dict:
    t = r["time"]
    tau = r["tau_coupling"]
    duration = t[-1] - t[0]
    stuck = stuck_time(t, r["mode"])
    return {
        "events": int(r["events"][-1]),
        "stuck": stuck,
        "stuck_pct": 100.0 * stuck / duration if duration > 0 else 0.0,
        "tau_mean": float(np.trapezoid(tau, t) / duration) if duration > 0 else float(tau[0]),
        "tau_peak": float(np.max(np.abs(tau))),
        "x_final": float(r["x"][-1]),
        "t_final": float(t[-1]),
    }


def shade_stuck(ax, t_ms, mode):
    """Grey bands where the thread friction group is stuck (mode == 0)."""
    ax.fill_between(t_ms, 0, 1, where=(mode == 0), step="post", color="0.85", lw=0,
                    transform=ax.get_xaxis_transform(), label="stuck (mode 0)")


def plot_comparison(results: dict, path: Path):
    """One row per model: the coupling torque (left) and the screw speed (right), stick phases
    shaded."""
    n = len(results)
    fig, axes = plt.subplots(n, 2, figsize=(13, 1.9 * n + 1.2), sharex=True, squeeze=False)
    for row, (identifier, r) in enumerate(results.items()):
        label = identifier.removeprefix("LeadScrew")
        t_ms = r["time"] * 1e3
        left, right = axes[row]
        for ax in (left, right):
            shade_stuck(ax, t_ms, r["mode"])
            ax.grid(True, alpha=0.3)
        left.plot(t_ms, r["tau_coupling"], lw=0.9, color="C0")
        right.plot(t_ms, r["omega"], lw=0.9, color="C1")
        left.set_ylabel(label, fontsize=9)
    axes[0][0].set_title("coupling torque k (theta_i - theta) [N m]")
    axes[0][1].set_title("lead screw speed omega [rad/s]; grey: stuck (mode 0)")
    axes[-1][0].set_xlabel("time [ms]")
    axes[-1][1].set_xlabel("time [ms]")
    fig.suptitle(
        f"Stick-slip of the lead screw models: speed drive, omega_in = {OMEGA_IN} rad/s, "
        f"F_load = {F_LOAD} N"
    )
    fig.tight_layout(rect=(0, 0, 1, 0.975))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def breakaway_torque(identifier: str) -> float:
    """Forward breakaway torque of the basic model, r_m xi (R - F0) + T0, xi at mu_s = -mu_coulomb
    (docs/physics.md §9, check 1 at rest: (5.11), (5.18), load on the flank N < 0)."""
    r_m = default(identifier, "r_m")
    # tan λ = |lead| / (2π r_m) (docs/physics.md §11.1)
    tl = abs(default(identifier, "lead")) / (2.0 * math.pi * r_m)
    mu_s = -default(identifier, "mu_coulomb")
    xi = (mu_s - tl) / (1.0 + mu_s * tl)
    return r_m * xi * (F_LOAD - default(identifier, "F0")) + default(identifier, "T0")


def plot_basic(identifier: str, r, path: Path):
    t_ms = r["time"] * 1e3
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    axes[0].plot(t_ms, r["tau_coupling"], lw=1.0, label="tau_coupling")
    axes[0].axhline(breakaway_torque(identifier), color="r", ls="--", lw=0.8,
                    label="forward breakaway torque r_m xi (R - F0) + T0")
    axes[0].set_ylabel("[N m]")
    axes[0].legend(fontsize=8, loc="lower right")
    axes[1].plot(t_ms, r["omega"], lw=1.0)
    axes[1].axhline(OMEGA_IN, color="gray", ls=":", lw=0.8)
    axes[1].set_ylabel("omega [rad/s]")
    shade_stuck(axes[0], t_ms, r["mode"])
    shade_stuck(axes[1], t_ms, r["mode"])
    axes[2].step(t_ms, r["mode"], where="post", lw=1.0)
    axes[2].set_ylabel("mode")
    axes[2].set_yticks([-1, 0, 1])
    axes[3].plot(t_ms, r["x"] * 1e6, lw=1.0)
    axes[3].set_ylabel("x [um]")
    axes[3].set_xlabel("time [ms]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{identifier}: stick-slip at omega_in = {OMEGA_IN} rad/s, F_load = {F_LOAD} N")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu-dir", type=Path, default=ROOT / "target" / "fmu")
    ap.add_argument("--out", type=Path, default=ROOT / "out")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    print(
        f"stick-slip demonstration: drive = speed, omega_in = {OMEGA_IN} rad/s, "
        f"F_load = {F_LOAD} N, {STOP_TIME} s, output every {OUTPUT_INTERVAL:g} s"
    )
    print(
        f"note: {ANTIBACKLASH}'s preload P = k_n delta_n = "
        f"{default(ANTIBACKLASH, 'k_n') * default(ANTIBACKLASH, 'delta_n'):g} N; with 100 N (delta_n = 1e-3 m) "
        "the main nut half lifts off at the first breakaway and the FMU reports "
        "'antibacklash contact lost'"
    )
    header = (
        f"{'model':34s} {'sect':>5s} {'events':>6s} {'stuck [s]':>10s} {'stuck':>7s} "
        f"{'mean tau [N m]':>14s} {'peak tau [N m]':>14s} {'final x [m]':>12s} {'wall [s]':>8s}"
    )
    print(header)
    print("-" * len(header))

    results, failures = {}, []
    t_all = time.perf_counter()
    for identifier, section, _title in MODELS:
        fmu = args.fmu_dir / f"{identifier}.fmu"
        log = Log()
        t0 = time.perf_counter()
        try:
            if not fmu.is_file():
                raise FileNotFoundError(f"{fmu} not found (build it: cargo run --release -p packaging)")
            r = fmpy.simulate_fmu(
                str(fmu),
                stop_time=STOP_TIME,
                output_interval=OUTPUT_INTERVAL,
                start_values=start_values(identifier),
                logger=log,
            )
        except Exception as e:  # report and go on with the next model
            detail = "; ".join(log.errors) if log.errors else str(e)
            failures.append(identifier)
            print(f"{identifier:34s} {section:>5s} ERROR: {detail}")
            if log.errors:
                print(f"{'':40s} ({e})")
            continue
        wall = time.perf_counter() - t0
        results[identifier] = r
        write_csv(str(args.out / f"demo_{identifier}.csv"), r)
        s = summarize(identifier, r)
        print(
            f"{identifier:34s} {section:>5s} {s['events']:6d} {s['stuck']:10.5f} "
            f"{s['stuck_pct']:6.1f}% {s['tau_mean']:14.6f} {s['tau_peak']:14.6f} "
            f"{s['x_final']:12.4e} {wall:8.2f}"
        )

    if results:
        plot_comparison(results, args.out / "demo.png")
    basic = MODELS[0][0]
    if basic in results:
        plot_basic(basic, results[basic], args.out / "demo_basic.png")
    written = [f"demo_{m}.csv" for m in results] + (["demo.png"] if results else [])
    if basic in results:
        written.append("demo_basic.png")
    print("-" * len(header))
    print(f"wrote {args.out}/: {', '.join(written)}")
    print(f"{len(results)} of {len(MODELS)} models simulated in {time.perf_counter() - t_all:.1f} s")
    if failures:
        print(f"FAILED: {', '.join(failures)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
