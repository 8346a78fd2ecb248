"""Stability map of steady sliding of the basic lead screw model (drive = speed).

    venv/bin/python examples/stability_map.py [--n 40] [--t-end 0.3] [--no-plot] [--no-timing]

Sweeps the (input speed omega, support damping c) plane on a Dask LocalCluster, one task per run,
one FMU instance per task (instantiated, run and freed inside the task, from one extraction of
the FMU that every worker shares). Each point is run from two starts:

- "sliding": steady sliding at omega (the closed form of check 1 of MODELS.md) with a 10 % speed
  kick: a small disturbance, which tests the linear (local) stability that examples/stability.md
  derives from (5.18);
- "breakaway": stuck, the coupling wound to 99.9 % of the breakaway torque: the start of every
  move from rest, a large disturbance.

Classification (comm. step 1 ms, t_end = 0.3 s, transient 0.05 s):
  stick-slip  any sample with mode == 0 after the transient (events are no criterion: at high
              speed the nut's inertia moves the load to the other flank, an event without a stick);
  growing     no stick, rms of omega - omega_in in the last 0.05 s above that of 0.05-0.1 s;
  stable      otherwise (the oscillation decays).

The sweep runs once on 1 worker and once on 2 (each single-threaded) and prints both times.
Writes examples/img/stability_map.png.
"""

import argparse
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
def parameters(md_or_unpacked, overrides=PARAMS):
    """The FMU's start values of its parameters, with `overrides`, as floats by name."""
    md = getattr(md_or_unpacked, "md", md_or_unpacked)
    p = {v.name: float(v.start) for v in md.modelVariables
         if v.causality == "parameter" and v.start is not None}
    p.update({k: float(v) for k, v in overrides.items()})
    return p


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
    the normal force of MODELS.md."""
    r, lam = p["r_m"], p["lead_angle"]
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
    r, tl = p["r_m"], math.tan(p["lead_angle"])
    xi, dxi, _, _, _ = steady(p, omega, load)
    return r * r * tl * p["c_x"] * (xi + omega * dxi) - r * (load - p["F0"]) * dxi


def breakaway_torque(p, load=F_LOAD):
    """Coupling torque at which the stuck drive breaks away forward (theta_dot = 0+)."""
    r, lam = p["r_m"], p["lead_angle"]
    tl = math.tan(lam)
    mu_s = -p["mu_coulomb"]  # resisting load: N < 0 (checked by `steady` at speed)
    xi = (mu_s - tl) / (1.0 + mu_s * tl)
    return r * xi * (load - p["F0"]) + p["T0"]


# ------------------------------------------------------------------ one run (one Dask task)
def spec(unpacked, params=PARAMS):
    """What a task needs to instantiate the FMU (picklable, read once by the master)."""
    md = unpacked.md
    return {"unzipdir": unpacked.unzipdir, "guid": md.guid,
            "model_identifier": md.coSimulation.modelIdentifier, "vr": dict(unpacked.vr),
            "params": parameters(md, params)}


def run_point(sp, omega, c, start, t_end=T_END, load=F_LOAD):
    """One FMU instance: runs the basic model at input speed omega with damping c from `start`
    ("sliding" or "breakaway"), frees it, returns (class, events after the transient, CPU
    seconds of the task)."""
    from fmpy.fmi2 import FMU2Slave

    cpu0 = time.process_time()
    vr = sp["vr"]
    p = {**sp["params"], "c": c}
    if start == "sliding":
        _, _, tau, _, _ = steady(p, omega, load)
        theta0, omega0 = -tau / p["k"], omega * (1.0 + KICK)
    else:
        theta0, omega0 = -0.999 * breakaway_torque(p, load) / p["k"], 0.0
    s = FMU2Slave(guid=sp["guid"], unzipDirectory=sp["unzipdir"],
                  modelIdentifier=sp["model_identifier"], instanceName="point")
    s.instantiate()
    try:
        s.setupExperiment(startTime=0.0)
        reals = {**{k: v for k, v in p.items() if k not in ("drive", "configuration")},
                 "theta_in": 0.0, "omega_in": omega, "F_load": load,
                 "theta": theta0, "omega": omega0}
        s.setReal([vr[k] for k in reals], list(reals.values()))
        s.setInteger([vr["drive"]], [int(p["drive"])])
        s.enterInitializationMode()
        s.exitInitializationMode()
        n = int(round(t_end / H))
        w = np.empty(n + 1)
        mode = np.empty(n + 1, dtype=int)
        ev = np.empty(n + 1, dtype=int)
        vr_w, vr_i = [vr["omega"]], [vr["mode"], vr["events"]]
        for k in range(n + 1):
            w[k] = s.getReal(vr_w)[0]
            mode[k], ev[k] = s.getInteger(vr_i)
            if k < n:
                s.doStep(k * H, H)
        s.terminate()
    except Exception:  # noqa: BLE001 - a failed run is a class of its own on the map
        return FAILED, -1, time.process_time() - cpu0
    finally:
        s.freeInstance()
    t = np.arange(n + 1) * H
    after = t >= T_TRANSIENT
    k_tr = int(np.argmax(after))
    extra = int(ev[-1] - ev[k_tr])
    if np.any(mode[after] == 0):
        return STICK_SLIP, extra, time.process_time() - cpu0
    first = (t >= T_TRANSIENT) & (t < T_TRANSIENT + 0.05)
    last = t >= t_end - 0.05
    a1 = float(np.sqrt(np.mean((w[first] - omega) ** 2)))
    a2 = float(np.sqrt(np.mean((w[last] - omega) ** 2)))
    cls = GROWING if a2 > a1 and a2 > 1e-9 * max(omega, 1.0) else STABLE
    return cls, 0, time.process_time() - cpu0


# ------------------------------------------------------------------ the sweep on Dask
def grid(n=40):
    omegas = np.geomspace(0.1, 100.0, n)
    cs = np.geomspace(1e-5, 1e-1, n)
    return omegas, cs


def sweep(client, sp, omegas, cs, start, t_end=T_END):
    """(classes[i_c, i_omega] of the grid, CPU seconds of all tasks), one Dask task per point."""
    pts = [(w, c) for c in cs for w in omegas]
    futs = client.map(run_point, [sp] * len(pts), [w for w, _ in pts], [c for _, c in pts],
                      [start] * len(pts), [t_end] * len(pts), pure=False)
    res = client.gather(futs)
    return np.array([r[0] for r in res]).reshape(len(cs), len(omegas)), sum(r[2] for r in res)


def cluster(n_workers):
    """A LocalCluster of single-threaded worker processes that can import this module."""
    from dask.distributed import Client, LocalCluster

    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(HERE)] + [q for q in os.environ.get("PYTHONPATH", "").split(os.pathsep) if q])
    lc = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                      dashboard_address=None)
    return lc, Client(lc)


def agreement(classes, omegas, cs, p, load=F_LOAD, margin=1.5):
    """Fraction of points agreeing with the linear prediction (stable iff c > c_crit), over all
    points and over those whose c is off the boundary by more than the factor `margin`."""
    cc = np.array([c_critical(p, w, load) for w in omegas])[None, :]
    c = cs[:, None]
    predicted_stable = c > cc
    found_stable = classes == STABLE
    agree = predicted_stable == found_stable
    off = (c > margin * cc) | (c < cc / margin)
    return float(agree.mean()), float(agree[off].mean()), int(off.sum())


def plot(maps, omegas, cs, p, path, load=F_LOAD):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    cmap = ListedColormap(["#8fd18f", "#f2c45a", "#e06c5a", "#444444"])
    fig, axes = plt.subplots(1, len(maps), figsize=(5.2 * len(maps), 4.4), sharey=True, dpi=80)
    w_fine = np.geomspace(omegas[0], omegas[-1], 300)
    cc = np.array([c_critical(p, w, load) for w in w_fine])
    for ax, (title, cl) in zip(np.atleast_1d(axes), maps.items()):
        ax.pcolormesh(omegas, cs, cl, cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
        ok = cc > 0
        ax.plot(w_fine[ok], cc[ok], "k-", lw=2, label="linearised (5.18): c = c_crit(ω)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(cs[0], cs[-1])
        ax.set_xlabel("input speed ω [rad/s]")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("support damping c [N m s/rad]")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(i)) for i in (STABLE, GROWING, STICK_SLIP)]
    handles.append(plt.Line2D([], [], color="k", lw=2))
    fig.legend(handles, [LABELS[STABLE], LABELS[GROWING], LABELS[STICK_SLIP],
                         "linear boundary c_crit(ω)"], loc="lower center", ncol=4, fontsize=9)
    fig.suptitle(f"Basic lead screw, drive = speed, k = {p['k']:g} N m/rad, R = {load:g} N: "
                 f"{len(cs)}×{len(omegas)} FMU runs per panel", fontsize=10)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="grid points per axis")
    ap.add_argument("--t-end", type=float, default=T_END)
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--no-timing", action="store_true", help="skip the 1-worker run")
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
        for nw in ([2] if args.no_timing else [1, 2]):
            t0 = time.perf_counter()
            lc, client = cluster(nw)
            t1 = time.perf_counter()
            maps, cpu = {}, 0.0
            for s in starts:
                maps[starts[s]], c_s = sweep(client, sp, omegas, cs, s, args.t_end)
                cpu += c_s
            t2 = time.perf_counter()
            client.close()
            lc.close()
            times[nw] = t2 - t1
            runs = len(starts) * len(omegas) * len(cs)
            print(f"{nw} worker(s): {runs} runs in {t2 - t1:.1f} s wall, {cpu:.1f} s CPU in the "
                  f"tasks ({1e3 * cpu / runs:.1f} ms per run; cluster start {t1 - t0:.1f} s; "
                  f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
            if results:
                same = all(np.array_equal(results[k], maps[k]) for k in maps)
                print(f"  classes identical to the 1-worker sweep: {same}")
            results = maps
        if len(times) == 2:
            print(f"speed-up on 2 workers vs 1: {times[1] / times[2]:.2f}")
        for title, cl in results.items():
            counts = {LABELS[k]: int((cl == k).sum()) for k in LABELS if (cl == k).any()}
            a_all, a_off, n_off = agreement(cl, omegas, cs, p)
            print(f"{title}: {counts}; agrees with the linear prediction at {100 * a_all:.1f} % "
                  f"of all points, {100 * a_off:.1f} % of the {n_off} points off the boundary by "
                  f"more than a factor 1.5 in c")
        print("c_crit(omega) [N m s/rad]: " + ", ".join(
            f"{w:g}: {c_critical(p, w):.3g}" for w in (0.1, 0.5, 1, 2, 4, 8)))
        if not args.no_plot:
            (HERE / "img").mkdir(exist_ok=True)
            plot(results, omegas, cs, p, HERE / "img" / "stability_map.png")
            print(f"wrote {HERE / 'img' / 'stability_map.png'}")
    finally:
        u.cleanup()


if __name__ == "__main__":
    main()
