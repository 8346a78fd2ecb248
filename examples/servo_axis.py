"""Servo axis: DC motor + PID position controller (pythonfmu FMUs) + basic lead screw (Rust FMU).

    venv/bin/python examples/servo_axis.py [--no-plot]

Couples the three FMUs through fmpy's FMU2Slave in a fixed-step Jacobi loop (all FMUs step from
the same outputs over the same communication step h):

    controller:  theta_m, omega_m            -> voltage   (direct feedthrough, read before the step)
    motor:       voltage, tau_load = tau_c   -> theta_m, omega_m, current, W_shaft
    lead screw:  theta_in = theta_m, omega_in = omega_m (drive = angle), F_load -> tau_coupling, ...

With drive = angle and no input derivative the lead screw FMU takes theta_i linear in the step,
theta_in + omega_in (t - t_k): the first-order extrapolation of the motor angle. The motor holds
tau_coupling over the step. Both FMUs integrate exactly within the step (the motor by the matrix
exponential, the lead screw with located events), so what is left is the coupling error.

Scenario: a move of the nut against a resisting load R = F_LOAD at a low speed set-point, where the
basic model sticks and slips (limit cycle in the position error, the coupling torque and the
mode), and at a higher set-point, where steady sliding is stable. Then the energy check: the work
the motor delivers through its shaft (tau_coupling held over the step, times omega_m) against the
work the lead screw receives through the coupling (tau_coupling(t) * d theta_i/dt, exact inside
the step), step by step, for h = 1 ms, 0.5 ms, 0.25 ms.
"""

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmus import Unpacked, ensure_fmus  # noqa: E402

HERE = Path(__file__).resolve().parent

# The lead screw of the servo axis: the FMU's defaults but for a softer coupling (see README:
# an explicit exchange every h must resolve the motor/coupling mode sqrt(k/J_m) * h << 1).
SCREW = {"k": 1.0, "drive": 1}
F_LOAD = -100.0  # N, resisting
MOTOR = {}  # the FMU's defaults: R = 2 ohm, L = 1 mH, k_t = 0.05 N m/A, J = 5e-5 kg m2
SLOW = 1.0  # rad/s: stick-slip (below the boundary of the stability map at the default c)
FAST = 70.0  # rad/s: steady sliding (above both boundaries of the stability map at the default c)
T_END = 1.5  # s
T_MOVE = 1.2  # s, duration of the move


def simulate(omega_set, h=1e-3, t_end=T_END, t_move=T_MOVE, fmus=None, screw=SCREW, load=F_LOAD,
             motor=MOTOR, input_derivatives=False):
    """Runs the coupled system; returns a dict of arrays sampled at the communication points."""
    paths = fmus or ensure_fmus()
    u_screw = Unpacked(paths["LeadScrewBasic"])
    u_motor = Unpacked(paths["DCMotor"])
    u_ctrl = Unpacked(paths["ServoController"])
    try:
        scr = u_screw.instance("screw", start_values={**screw, "F_load": load})
        mot = u_motor.instance("motor", start_values=motor)
        ctl = u_ctrl.instance(
            "controller",
            start_values={"omega_set": omega_set, "theta_move": omega_set * t_move},
        )
        n = int(round(t_end / h))
        names_s = ["tau_coupling", "x", "v", "theta", "omega", "W_input", "E_stored", "E_dissipated"]
        names_m = ["theta", "omega", "current", "W_shaft"]
        vr_s, vr_m = scr.refs(names_s), mot.refs(names_m)
        vr_mode = scr.refs(["mode", "events"])
        vr_c_in, vr_c_out = ctl.refs(["theta_m", "omega_m"]), ctl.refs(["voltage", "theta_ref"])
        vr_m_in = mot.refs(["voltage", "tau_load"])
        vr_s_in = scr.refs(["theta_in", "omega_in"])
        rec_s = np.empty((n + 1, len(names_s)))
        rec_m = np.empty((n + 1, len(names_m)))
        rec_c = np.empty((n + 1, 2))
        rec_i = np.empty((n + 1, 2), dtype=int)
        t = 0.0
        for k in range(n + 1):
            s_out = scr.slave.getReal(vr_s)
            m_out = mot.slave.getReal(vr_m)
            ctl.slave.setReal(vr_c_in, m_out[:2])
            c_out = ctl.slave.getReal(vr_c_out)
            rec_s[k], rec_m[k], rec_c[k] = s_out, m_out, c_out
            rec_i[k] = scr.slave.getInteger(vr_mode)
            if k == n:
                break
            mot.slave.setReal(vr_m_in, [c_out[0], s_out[0]])
            scr.slave.setReal(vr_s_in, m_out[:2])
            if input_derivatives:
                scr.slave.setRealInputDerivatives(vr_s_in[:1], [1], m_out[1:2])
            t = k * h
            for fmu in (ctl, mot, scr):
                fmu.slave.doStep(t, h)
        for fmu in (ctl, mot, scr):
            fmu.free()
    finally:
        for u in (u_screw, u_motor, u_ctrl):
            u.cleanup()
    out = {f"screw_{nm}": rec_s[:, i] for i, nm in enumerate(names_s)}
    out.update({f"motor_{nm}": rec_m[:, i] for i, nm in enumerate(names_m)})
    out["voltage"], out["theta_ref"] = rec_c[:, 0], rec_c[:, 1]
    out["mode"], out["events"] = rec_i[:, 0], rec_i[:, 1]
    out["t"] = np.arange(n + 1) * h
    out["h"] = h
    out["load"] = load
    p = u_screw.parameters(screw)
    # the lead per radian, r_m tan(lambda) = |lead| / (2 pi) (docs/physics.md §11.1)
    out["x_ref"] = abs(p["lead"]) / (2.0 * np.pi) * out["theta_ref"]
    return out


def power_check(r):
    """Step-averaged power: motor shaft vs lead screw coupling. Returns (rms error, rms power, the
    accumulated energy difference at the end, the coupling work)."""
    h = r["h"]
    p_motor = np.diff(r["motor_W_shaft"]) / h
    w_coupling = r["screw_W_input"] - r["load"] * (r["screw_x"] - r["screw_x"][0])
    p_screw = np.diff(w_coupling) / h
    err = p_motor - p_screw
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    return rms(err), rms(p_screw), float(r["motor_W_shaft"][-1] - w_coupling[-1]), float(w_coupling[-1])


def sticks_during_move(r, t_from=0.1, t_to=T_MOVE):
    """Number of times the threads stick between t_from and t_to (transitions into mode 0)."""
    t = r["t"][1:]
    into = (r["mode"][1:] == 0) & (r["mode"][:-1] != 0)
    return int(np.sum(into & (t > t_from) & (t < t_to)))


def plot(slow, fast, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 2, figsize=(10, 6.6), sharex="col", dpi=80)
    for j, (r, title) in enumerate(
        [(slow, f"set-point {SLOW:g} rad/s: stick-slip"), (fast, f"set-point {FAST:g} rad/s: steady sliding")]
    ):
        t = r["t"]
        ax[0, j].plot(t, 1e6 * (r["x_ref"] - r["screw_x"]), lw=0.8)
        ax[0, j].set_ylabel("nut position error [µm]")
        ax[0, j].set_title(title, fontsize=10)
        ax[1, j].plot(t, r["screw_tau_coupling"], lw=0.8, color="C1")
        ax[1, j].set_ylabel("τ_coupling [N m]")
        ax[2, j].step(t, r["mode"], where="post", lw=0.8, color="C2")
        ax[2, j].set_ylabel("mode")
        ax[2, j].set_yticks([-1, 0, 1])
        ax[2, j].set_ylim(-1.3, 1.3)
        ax[2, j].set_xlabel("t [s]")
        for a in ax[:, j]:
            a.grid(alpha=0.3)
    fig.suptitle(
        f"Servo axis (DC motor + PID + basic lead screw, k = {SCREW['k']:g} N m/rad, "
        f"R = {F_LOAD:g} N), FMU2Slave loop, h = {1e3 * slow['h']:g} ms",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    fmus = ensure_fmus()
    t0 = time.perf_counter()
    slow = simulate(SLOW, fmus=fmus)
    fast = simulate(FAST, fmus=fmus)
    print(f"two runs of {T_END} s at h = 1 ms: {time.perf_counter() - t0:.1f} s")
    for name, r in (("slow", slow), ("fast", fast)):
        sel = (r["t"] > 0.3) & (r["t"] < T_MOVE)
        e = 1e6 * (r["x_ref"] - r["screw_x"])[sel]
        print(
            f"{name}: set-point {r['theta_ref'][-1] / T_MOVE:g} rad/s, {sticks_during_move(r)} sticks "
            f"during the move, stuck at "
            f"{100 * np.mean(r['mode'][sel] == 0):.0f} % of the points in 0.3-{T_MOVE} s, "
            f"events {r['events'][-1]}, position error {e.min():.2f} .. {e.max():.2f} µm, "
            f"tau_coupling {r['screw_tau_coupling'][sel].min():.4f} .. {r['screw_tau_coupling'][sel].max():.4f} N m"
        )
    print("energy check (slow run): step-averaged shaft power of the motor vs coupling power of the screw")
    prev = None
    for h in (1e-3, 5e-4, 2.5e-4):
        r = slow if h == 1e-3 else simulate(SLOW, h=h, fmus=fmus)
        e_rms, p_rms, de, w = power_check(r)
        ratio = "" if prev is None else f", ratio to h = {2e3 * h:g} ms: {prev / e_rms:.2f}"
        print(
            f"  h = {1e3 * h:5.3g} ms: rms power error {1e3 * e_rms:.4f} mW (rms power {1e3 * p_rms:.3f} mW), "
            f"energy difference at the end {1e6 * de:+.3f} µJ of {1e3 * w:.3f} mJ{ratio}"
        )
        prev = e_rms
    if not args.no_plot:
        (HERE / "img").mkdir(exist_ok=True)
        plot(slow, fast, HERE / "img" / "servo_axis.png")
        print(f"wrote {HERE / 'img' / 'servo_axis.png'}")


if __name__ == "__main__":
    main()
    # pythonfmu 0.7.0's FMUs (the motor and the controller) finalize their embedded interpreter
    # from the shared library's destructor at process exit and read memory that is freed by
    # then (valgrind: invalid read in finalizePythonInterpreter of DCMotor.so, a block allocated
    # by its pythonfmu::createInstance); depending on the heap layout that aborts the process
    # ("corrupted double-linked list") after all the work is done. Everything is written and
    # every instance freed at this point, so leave without running the library destructors.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
