"""Stability map of steady sliding of the basic lead screw model (drive = speed).

    venv/bin/python examples/stability_map.py [--n 40] [--t-end 0.3] [--repeat 1] [--no-timing]
                                              [--no-plot]

Sweeps the (input speed omega, support damping c) plane on a Dask LocalCluster: one task per row
of the map (one c, every omega), one FMU instance per task (instantiated inside the task from one
extraction of the FMU that every worker shares, reset between the runs of the row, freed at the
end; a row of 40 runs keeps Dask's per-task cost small against the work). Each point is run from
two starts:

- "sliding": steady sliding at omega (the closed form of check 1, docs/physics.md §9) with a 10 % speed
  kick: a small disturbance, which tests the linear (local) stability that examples/stability.md
  derives from (5.18);
- "breakaway": stuck, the coupling wound to 99.9 % of the breakaway torque: the start of every
  move from rest, a large disturbance.

Classification (comm. step 1 ms, t_end = 0.3 s, transient 0.05 s):
  stick-slip  any sample with mode == 0 after the transient (events are no criterion: at high
              speed the nut's inertia moves the load to the other flank, an event without a stick);
  growing     no stick, rms of omega - omega_in in the last 0.05 s above that of 0.05-0.1 s;
  stable      otherwise (the oscillation decays).

The sweep runs on 1 worker and on 2 (each single-threaded), alternately `--repeat` times each, and
prints every time, the best of each and their ratio (on a machine shared with other work the best
is the least disturbed).
Writes examples/img/stability_map.png.
"""

import argparse
import contextlib
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

# The drive of the map: the servo axis' lead screw (soft coupling, resisting load), speed-driven.
PARAMS = {"k": 1.0, "drive": 2}
F_LOAD = -100.0
T_END, H, T_TRANSIENT = 0.3, 1e-3, 0.05
KICK = 0.1
STABLE, GROWING, STICK_SLIP, FAILED = 0, 1, 2, 3
LABELS = {STABLE: "stable sliding", GROWING: "growing oscillation", STICK_SLIP: "stick-slip",
          FAILED: "FMU error"}


# ------------------------------------------------------------------ linear theory (stability.md)
def parameters(unpacked, overrides=PARAMS):
    """The FMU's parameter start values with the map's `overrides` (fmus.Unpacked.parameters)."""
    return unpacked.parameters(overrides)


def lead_angle(p):
    """The lead angle the FMU calculates from its lead: atan(|lead| / (2 pi r_m)) (docs/physics.md §11.1)."""
    return math.atan(abs(p["lead"]) / (2.0 * math.pi * p["r_m"]))


def mu(p, v):
    """Tustin law (5.1) at the sliding speed v (m/s) and its slope dmu/dv (v != 0)."""
    a = abs(v)
    e = math.exp(-a / p["v_stribeck"])
    m = p["mu_coulomb"] + p["mu_stribeck"] * (e - 1.0) + p["mu_viscous"] * a
    dm = (-p["mu_stribeck"] / p["v_stribeck"] * e + p["mu_viscous"]) * math.copysign(1.0, v)
    return m, dm


def steady(p, omega, load):
    """Steady sliding at theta_dot = omega > 0 with the resisting load: (xi, d xi/d theta_dot,
    coupling torque, effective inertia, sgn N). The flank (sign of N) is the consistent one of
    the normal force of docs/physics.md §4.1."""
    r, lam = p["r_m"], lead_angle(p)
    tl = math.tan(lam)
    s = 1.0
    v_s = r * omega / math.cos(lam)
    m_, dm = mu(p, v_s)
    for sn in (-1.0, 1.0):
        mu_s = m_ * s * sn
        xi = (mu_s - tl) / (1.0 + mu_s * tl)
        tau = (p["c"] - r * r * tl * xi * p["c_x"]) * omega + r * xi * (load - p["F0"] * s) + p["T0"] * s
        i_eff = p["I"] - r * r * tl * xi * p["m"]
        # N at steady sliding, k(theta - theta_i) = -tau
        num = ((load - p["F0"] * s) * p["I"] - p["I"] * p["c_x"] * r * tl * omega
               + p["m"] * r * tl * (-tau + p["c"] * omega + p["T0"] * s))
        n = num / ((math.cos(lam) + mu_s * math.sin(lam)) * i_eff)
        if math.copysign(1.0, n) == sn:
            dxi = (1.0 + tl * tl) / (1.0 + mu_s * tl) ** 2 * s * sn * dm * r / math.cos(lam)
            return xi, dxi, tau, i_eff, sn
    raise ValueError(f"no consistent flank at omega = {omega}")


def c_critical(p, omega, load=F_LOAD):
    """The support damping c above which steady sliding at omega is linearly stable:
    c_crit = r_m^2 tan(l) c_x (xi + omega xi') - r_m (R - F0) xi'   (examples/stability.md)."""
    r, tl = p["r_m"], math.tan(lead_angle(p))
    xi, dxi, _, _, _ = steady(p, omega, load)
    return r * r * tl * p["c_x"] * (xi + omega * dxi) - r * (load - p["F0"]) * dxi


def breakaway_torque(p, load=F_LOAD):
    """Coupling torque at which the stuck drive breaks away forward (theta_dot = 0+)."""
    r, lam = p["r_m"], lead_angle(p)
    tl = math.tan(lam)
    mu_s = -p["mu_coulomb"]  # resisting load: N < 0 (checked by `steady` at speed)
    xi = (mu_s - tl) / (1.0 + mu_s * tl)
    return r * xi * (load - p["F0"]) + p["T0"]


def effective_damping(p, omega, load=F_LOAD):
    """G'(omega) of examples/stability.md: c - c_crit(omega)."""
    return p["c"] - c_critical(p, omega, load)


def restick_linear(p, omega, load=F_LOAD, periods=4):
    """Whether the linearised drive, started at breakaway (theta_dot = 0, coupling torque = the
    breakaway torque), comes back to theta_dot <= 0 within `periods` periods: the estimate of the
    right panel (examples/stability.md, "From breakaway"). Linearly unstable points count as
    sticking."""
    g1 = effective_damping(p, omega, load)
    if g1 <= 0.0:
        return True
    _, _, tau_k, i_eff, _ = steady(p, omega, load)
    k = p["k"]
    phi0 = -(breakaway_torque(p, load) - tau_k) / k
    lam = np.roots([i_eff, g1, k]).astype(complex)
    if abs(lam[0] - lam[1]) < 1e-9 * abs(lam[0]):
        lam[1] *= 1.0 + 1e-6  # critically damped: a nearby distinct pair is good enough
    a = np.linalg.solve(np.array([[1.0, 1.0], lam]), np.array([phi0, -omega], dtype=complex))
    t = np.linspace(0.0, periods * 2.0 * math.pi * math.sqrt(i_eff / k), 4000)[1:]
    v = omega + (a[0] * lam[0] * np.exp(lam[0] * t) + a[1] * lam[1] * np.exp(lam[1] * t)).real
    return bool(np.any(v < 0.0))


def c_breakaway_linear(p, omega, load=F_LOAD, lo=1e-7, hi=1.0):
    """The smallest c (bisection in log c) at which `restick_linear` says no re-stick."""
    q = dict(p)
    q["c"] = hi
    if restick_linear(q, omega, load):
        return math.nan
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        q["c"] = mid
        lo, hi = (mid, hi) if restick_linear(q, omega, load) else (lo, mid)
    return hi


# ------------------------------------------------------------------ one run (one Dask task)
def spec(unpacked, params=PARAMS):
    """What a task needs to instantiate the FMU (picklable, read once by the master)."""
    md = unpacked.md
    return {"unzipdir": unpacked.unzipdir, "guid": md.guid,
            "model_identifier": md.coSimulation.modelIdentifier, "vr": dict(unpacked.vr),
            "params": parameters(unpacked, params)}


def initial_state(p, omega, start, load=F_LOAD):
    """(theta(0), omega(0)) of a run, with theta_i(0) = 0: steady sliding with the speed kick,
    or stuck at 99.9 % of the breakaway torque."""
    if start == "sliding":
        _, _, tau, _, _ = steady(p, omega, load)
        return -tau / p["k"], omega * (1.0 + KICK)
    if start == "breakaway":
        return -0.999 * breakaway_torque(p, load) / p["k"], 0.0
    raise ValueError(f"start {start!r}: 'sliding' or 'breakaway'")


def run_values(p, omega, theta0, omega0, load=F_LOAD):
    """The start values of one run: parameters `p` (with drive), theta_i(0) = 0, omega_in,
    F_load and the initial state."""
    return {**{k: v for k, v in p.items() if k != "configuration"},
            "theta_in": 0.0, "omega_in": omega, "F_load": load, "theta": theta0, "omega": omega0}


def classify(w, mode, omega, t_end):
    """The class of a run from omega and mode sampled every H from t = 0 (module docstring)."""
    t = np.arange(len(w)) * H
    if np.any(mode[t >= T_TRANSIENT] == 0):
        return STICK_SLIP
    first = (t >= T_TRANSIENT) & (t < T_TRANSIENT + 0.05)
    last = t >= t_end - 0.05
    a1 = float(np.sqrt(np.mean((w[first] - omega) ** 2)))
    a2 = float(np.sqrt(np.mean((w[last] - omega) ** 2)))
    return GROWING if a2 > a1 and a2 > 1e-9 * max(omega, 1.0) else STABLE


def _instantiate(sp, name):
    from fmpy.fmi2 import FMU2Slave

    s = FMU2Slave(guid=sp["guid"], unzipDirectory=sp["unzipdir"],
                  modelIdentifier=sp["model_identifier"], instanceName=name)
    s.instantiate()
    return s


def _run(s, sp, omega, c, start, t_end, load):
    """One run on the instantiated (or reset) slave `s`; returns its class."""
    vr = sp["vr"]
    p = {**sp["params"], "c": c}
    theta0, omega0 = initial_state(p, omega, start, load)
    try:
        s.setupExperiment(startTime=0.0)
        values = run_values(p, omega, theta0, omega0, load)
        drive = int(values.pop("drive"))
        s.setReal([vr[k] for k in values], list(values.values()))
        s.setInteger([vr["drive"]], [drive])
        s.enterInitializationMode()
        s.exitInitializationMode()
        n = int(round(t_end / H))
        w = np.empty(n + 1)
        mode = np.empty(n + 1, dtype=int)
        vr_w, vr_m = [vr["omega"]], [vr["mode"]]
        for k in range(n + 1):
            w[k] = s.getReal(vr_w)[0]
            mode[k] = s.getInteger(vr_m)[0]
            if k < n:
                s.doStep(k * H, H)
        s.terminate()
    except Exception:  # noqa: BLE001 - a failed run is a class of its own on the map
        return FAILED
    return classify(w, mode, omega, t_end)


def run_point(sp, omega, c, start, t_end=T_END, load=F_LOAD):
    """One run in an FMU instance of its own: the class of (omega, c) from `start` ("sliding"
    or "breakaway")."""
    s = _instantiate(sp, "point")
    try:
        return _run(s, sp, omega, c, start, t_end, load)
    finally:
        s.freeInstance()


def run_row(sp, omegas, c, start, t_end=T_END, load=F_LOAD):
    """One Dask task: the row of the map at damping c. It makes one FMU instance, runs every
    omega in it (fmi2Reset between runs) and frees it; returns (classes, CPU seconds)."""
    cpu0 = time.process_time()
    s = _instantiate(sp, f"row c={c:g}")
    try:
        classes = []
        for i, omega in enumerate(omegas):
            if i:
                s.reset()
            classes.append(_run(s, sp, omega, c, start, t_end, load))
    finally:
        s.freeInstance()
    return classes, time.process_time() - cpu0


# ------------------------------------------------------------------ the sweep on Dask
def grid(n=40):
    omegas = np.geomspace(0.1, 100.0, n)
    cs = np.geomspace(1e-5, 1e-1, n)
    return omegas, cs


def sweep(client, sp, omegas, cs, start, t_end=T_END):
    """(classes[i_c, i_omega] of the grid, CPU seconds of all tasks): one Dask task per row."""
    omegas = [float(w) for w in omegas]
    futs = client.map(run_row, [sp] * len(cs), [omegas] * len(cs), [float(c) for c in cs],
                      [start] * len(cs), [t_end] * len(cs), pure=False)
    res = client.gather(futs)
    return np.array([r[0] for r in res]), sum(r[1] for r in res)


@contextlib.contextmanager
def cluster(n_workers):
    """A Client of a LocalCluster of single-threaded worker processes that can import this
    module (PYTHONPATH while they start); closed, client first, on exit."""
    from dask.distributed import Client, LocalCluster

    saved = os.environ.get("PYTHONPATH")
    os.environ["PYTHONPATH"] = os.pathsep.join([str(HERE)] + ([saved] if saved else []))
    try:
        with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as lc, Client(lc) as client:
            yield client
    finally:
        if saved is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = saved


def agreement(classes, cs, c_boundary, margin=1.5):
    """Agreement of the classes with "stable iff c > c_boundary(omega)" (c_boundary per column):
    (fraction of all points, fraction of the points off the boundary by more than the factor
    `margin` in c, number of those points)."""
    cb = np.asarray(c_boundary)[None, :]
    c = cs[:, None]
    agree = (c > cb) == (classes == STABLE)
    off = (c > margin * cb) | (c < cb / margin)
    return float(agree.mean()), float(agree[off].mean()), int(off.sum())


def plot(maps, omegas, cs, p, path, c_default, load=F_LOAD):
    import matplotlib
    import servo_axis

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#8fd18f", "#f2c45a", "#e06c5a", "#444444"])
    fig, axes = plt.subplots(1, len(maps), figsize=(5.2 * len(maps), 4.7), sharey=True, dpi=80)
    w_fine = np.geomspace(omegas[0], omegas[-1], 300)
    cc = np.array([c_critical(p, w, load) for w in w_fine])
    cb = np.array([c_breakaway_linear(p, w, load) for w in w_fine])
    for ax, (title, cl) in zip(np.atleast_1d(axes), maps.items()):
        ax.pcolormesh(omegas, cs, cl, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
        ok = cc > 0
        ax.plot(w_fine[ok], cc[ok], "k-", lw=2)
        if "breakaway" in title:
            ax.plot(w_fine, cb, "k--", lw=1.5)
        # the servo axis' set-points (examples/servo_axis.py) at the FMU's default c
        for w, m in ((servo_axis.SLOW, "o"), (servo_axis.FAST, "s")):
            ax.plot([w], [c_default], m, ms=8, mfc="white", mec="k")
            ax.annotate(f"servo {w:g} rad/s", (w, c_default), textcoords="offset points",
                        xytext=(6, 6), fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(cs[0], cs[-1])
        ax.set_xlabel("input speed ω [rad/s]")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("support damping c [N m s/rad]")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i)) for i in (STABLE, GROWING, STICK_SLIP)]
    handles.append(plt.Line2D([], [], color="k", lw=2))
    handles.append(plt.Line2D([], [], color="k", lw=1.5, ls="--"))
    fig.legend(handles, [LABELS[STABLE], LABELS[GROWING], LABELS[STICK_SLIP],
                         "linear stability boundary c_crit(ω)",
                         "linearised oscillator from breakaway: no re-stick above"],
               loc="lower center", ncol=3, fontsize=9)
    fig.suptitle(f"Basic lead screw, drive = speed, k = {p['k']:g} N m/rad, R = {load:g} N: "
                 f"{len(cs)}×{len(omegas)} FMU runs per panel", fontsize=10)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="grid points per axis")
    ap.add_argument("--t-end", type=float, default=T_END)
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--no-timing", action="store_true", help="skip the 1-worker run")
    ap.add_argument("--repeat", type=int, default=1, help="timing runs per worker count")
    args = ap.parse_args(argv)
    from fmus import Unpacked, ensure_fmus

    u = Unpacked(ensure_fmus(("LeadScrewBasic",))["LeadScrewBasic"])
    p = parameters(u)
    omegas, cs = grid(args.n)
    sp = spec(u)
    starts = {"sliding": "from steady sliding + 10 % speed kick",
              "breakaway": "from stick at 99.9 % of the breakaway torque"}
    results, times = {}, {}
    try:
        for nw in ([2] if args.no_timing else [1, 2] * max(1, args.repeat)):
            t0 = time.perf_counter()
            with cluster(nw) as client:
                t1, m1 = time.perf_counter(), time.process_time()
                maps, cpu = {}, 0.0
                for s in starts:
                    maps[starts[s]], c_s = sweep(client, sp, omegas, cs, s, args.t_end)
                    cpu += c_s
                t2, m2 = time.perf_counter(), time.process_time()
            times.setdefault(nw, []).append(t2 - t1)
            runs = len(starts) * len(omegas) * len(cs)
            print(f"{nw} worker(s): {runs} runs in {t2 - t1:.1f} s wall, {cpu:.1f} s CPU in the "
                  f"tasks ({1e3 * cpu / runs:.1f} ms per run; task CPU / wall = "
                  f"{cpu / (t2 - t1):.2f}), {m2 - m1:.1f} s CPU in the client and "
                  f"scheduler (cluster start {t1 - t0:.1f} s; "
                  f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
            if results:
                same = all(np.array_equal(results[k], maps[k]) for k in maps)
                print(f"  classes identical to the 1-worker sweep: {same}")
            results = maps
        if len(times) == 2:
            b1, b2 = min(times[1]), min(times[2])
            print(f"best of {len(times[1])}: 1 worker {b1:.1f} s, 2 workers {b2:.1f} s; "
                  f"speed-up on 2 workers vs 1: {b1 / b2:.2f}")
        cc = np.array([c_critical(p, w) for w in omegas])
        cb = np.array([c_breakaway_linear(p, w) for w in omegas])
        unstable = cs[:, None] < cc[None, :]
        for title, cl in results.items():
            counts = {LABELS[k]: int((cl == k).sum()) for k in LABELS if (cl == k).any()}
            print(f"{title}: {counts}")
            a_all, a_off, n_off = agreement(cl, cs, cc)
            print(f"  vs the linear boundary: agrees at {100 * a_all:.1f} % of all points, "
                  f"{100 * a_off:.1f} % of the {n_off} points off it by more than a factor 1.5 in c; "
                  f"linearly unstable points not stable: {int((cl[unstable] != STABLE).sum())} of "
                  f"{int(unstable.sum())}; linearly stable points not stable: "
                  f"{int((cl[~unstable] != STABLE).sum())} of {int((~unstable).sum())}")
            b_all, b_off, nb_off = agreement(cl, cs, np.nan_to_num(cb, nan=np.inf))
            print(f"  vs the breakaway estimate: agrees at {100 * b_all:.1f} % of all points, "
                  f"{100 * b_off:.1f} % of the {nb_off} points off it by more than a factor 1.5")
        print("c_crit(omega) [N m s/rad]: " + ", ".join(
            f"{w:g}: {c_critical(p, w):.3g}" for w in (0.1, 0.5, 1, 2, 4, 8)))
        if not args.no_plot:
            (HERE / "img").mkdir(exist_ok=True)
            plot(results, omegas, cs, p, HERE / "img" / "stability_map.png",
                 parameters(u, {})["c"])
            print(f"wrote {HERE / 'img' / 'stability_map.png'}")
    finally:
        u.cleanup()


if __name__ == "__main__":
    main()
