"""Servo axis: DC motor + PID position controller (pythonfmu FMUs) + basic lead screw (Rust FMU).

    venv/bin/python examples/servo_axis.py [--no-plot] [--set-points]

Couples the FMUs through fmpy's FMU2Slave in a fixed-step loop over the communication step h, in
two arrangements, both on the book's coupling k = 100 N m/rad, and with two masters: sequential
(the example's: the FMU that owns the rotor steps first, the other one then steps over the same
interval with the rotor's mean speed over it) or Jacobi (all FMUs step from the outputs at t_k,
as libcosim's fixed-step algorithm does).

torque (the arrangement of the example): the lead screw FMU in torque drive owns the motor's rotor
(J_motor = the motor's J, c_motor = its b); the motor FMU is only the armature circuit.

    controller:        theta_m, omega_m = theta_motor, omega_motor of the screw -> voltage
    lead screw:        tau_motor = torque (drive = torque), F_load    -> theta_motor, omega_motor, ...
    motor (electric):  voltage, omega = the rotor's mean speed over the step (sequential)
                       or omega_motor at t_k (Jacobi)                 -> current, torque, W_shaft

angle (for contrast): the motor FMU holds the rotor, the lead screw FMU follows its angle.

    controller:  theta_m, omega_m                  -> voltage
    motor:       voltage, tau_load = tau_coupling  -> theta_m, omega_m, current, W_shaft
    lead screw:  theta_in = theta_m, omega_in = omega_m (drive = angle), F_load -> tau_coupling, ...

In the angle arrangement the rotor (one side of the exchange) and the stiff coupling (the other)
make a mode at sqrt(k/J) = 1414 rad/s that an explicit exchange every h cannot resolve; in the
torque arrangement that mode is inside the lead screw FMU, and the rotor rings on the coupling
there (omega h = 1.4 at 1 ms). The armature circuit's back-EMF integral over a step is k_t times
the angle the rotor turned in it: the sequential master hands it the rotor's mean speed over the
step, (theta(t_k + h) - theta(t_k)) / h, which carries that angle exactly, while the speed at t_k
(the Jacobi master's) aliases the ringing. Every FMU integrates exactly within its step (the
motors by the matrix exponential or the exponential of the current, the lead screw with located
events), so what is left is the coupling error: the power check compares the work the motor
side delivers (its W_shaft, with its inputs held over the step) with the work the lead screw
receives through the same port (tau_coupling d theta_i/dt, resp. tau_motor d theta_i/dt, exact
inside the step), step by step.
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

F_LOAD = -100.0  # N, resisting
# The motor: the FMUs' defaults, R = 2 ohm, L = 1 mH, k_t = 0.05 N m/A, J = 5e-5 kg m2,
# b = 1e-5 N m s/rad; in the torque arrangement J and b are the lead screw FMU's rotor.
MOTOR = {"R": 2.0, "L": 1.0e-3, "k_t": 0.05, "J": 5.0e-5, "b": 1.0e-5}
# The lead screw: the FMU's defaults (k = 100 N m/rad), the drive by arrangement.
SCREW = {}
SLOW = 1.0  # rad/s: stick-slip (below the stability boundary at the default c)
FAST = 70.0  # rad/s: steady sliding
T_END = 0.6  # s
T_MOVE = 1.2  # s, duration of the move (past T_END: the ramp goes on to the end)
ARRANGEMENTS = ("angle", "torque")
MASTERS = ("sequential", "jacobi")
FMU_NAMES = ("LeadScrewBasic", "DCMotor", "DCMotorElectrical", "ServoController")


def simulate(omega_set, h=1e-3, t_end=T_END, t_move=T_MOVE, fmus=None, arrangement="torque",
             master="sequential", screw=SCREW, load=F_LOAD, motor=MOTOR, input_derivatives=False,
             feedthrough=True, ns_grid=False):
    """Runs the coupled system; returns a dict of arrays sampled at the communication points:
    `t`, `motor_omega`, `motor_theta`, `current`, `tau_coupling`, `x`, `x_ref`, `theta_ref`,
    `voltage`, `mode`, `events`, `W_motor` (the motor side's W_shaft) and `W_screw` (the work the
    lead screw receives through the motor port: W_input less the load's work).

    master = "sequential": the FMU that owns the rotor steps first with the other side's output
    at t_k held, and the other FMU then steps over the same interval with the rotor's mean speed
    over it, (theta(t_k + h) - theta(t_k)) / h. master = "jacobi": all FMUs step from the outputs
    at t_k, the rotor speed handed over is the instantaneous one at t_k. feedthrough=False reads
    the controller's voltage before its inputs of t_k are set (the voltage at t_k from the
    measurement of t_k - h) at every communication point after the first, as a master does that
    resolves the connections once at the initialization and afterwards transfers the outputs of
    all FMUs after their steps (libcosim's fixed-step algorithm). ns_grid=True steps on
    libcosim's time grid: t_k = k h in integer nanoseconds, converted to seconds, and the step
    size the difference of two such times (which differs from h in the last bits)."""
    if arrangement not in ARRANGEMENTS:
        raise ValueError(f"arrangement {arrangement!r}: one of {ARRANGEMENTS}")
    if master not in MASTERS:
        raise ValueError(f"master {master!r}: one of {MASTERS}")
    torque = arrangement == "torque"
    sequential = master == "sequential"
    paths = fmus or ensure_fmus(FMU_NAMES)
    u_screw = Unpacked(paths["LeadScrewBasic"])
    u_motor = Unpacked(paths["DCMotorElectrical" if torque else "DCMotor"])
    u_ctrl = Unpacked(paths["ServoController"])
    electric = {k: motor[k] for k in ("R", "L", "k_t")}
    if torque:
        # the rotor starts at rest, as the motor's does in the angle arrangement (in torque
        # drive the start value of omega_in is the rotor's initial speed, docs/physics.md §3.9)
        s_start = {"drive": 3, "J_motor": motor["J"], "c_motor": motor["b"], "omega_in": 0.0,
                   **screw, "F_load": load}
        m_start = electric
    else:
        s_start = {"drive": 1, **screw, "F_load": load}
        m_start = dict(motor)
    try:
        scr = u_screw.instance("screw", start_values=s_start)
        mot = u_motor.instance("motor", start_values=m_start)
        ctl = u_ctrl.instance(
            "controller",
            start_values={"omega_set": omega_set, "theta_move": omega_set * t_move},
        )
        n = int(round(t_end / h))
        h_ns = int(round(h * 1e9))
        names_s = ["tau_coupling", "x", "theta_motor", "omega_motor", "W_input"]
        names_m = ["current", "W_shaft"] + (["torque"] if torque else ["theta", "omega"])
        vr_s, vr_m = scr.refs(names_s), mot.refs(names_m)
        vr_mode = scr.refs(["mode", "events"])
        vr_c_in, vr_c_out = ctl.refs(["theta_m", "omega_m"]), ctl.refs(["voltage", "theta_ref"])
        if torque:
            vr_m_in = mot.refs(["voltage", "omega"])
            vr_s_in = scr.refs(["tau_motor"])
        else:
            vr_m_in = mot.refs(["voltage", "tau_load"])
            vr_s_in = scr.refs(["theta_in", "omega_in"])
        rec_s = np.empty((n + 1, len(names_s)))
        rec_m = np.empty((n + 1, len(names_m)))
        rec_c = np.empty((n + 1, 2))
        rec_i = np.empty((n + 1, 2), dtype=int)
        for k in range(n + 1):
            s_out = scr.slave.getReal(vr_s)
            m_out = mot.slave.getReal(vr_m)
            # the rotor's angle and speed: the screw's (torque) or the motor's (angle)
            rotor = s_out[2:4] if torque else m_out[2:4]
            lagged = not feedthrough and k > 0
            if lagged:
                c_out = ctl.slave.getReal(vr_c_out)
            ctl.slave.setReal(vr_c_in, rotor)
            if not lagged:
                c_out = ctl.slave.getReal(vr_c_out)
            rec_s[k], rec_m[k], rec_c[k] = s_out, m_out, c_out
            rec_i[k] = scr.slave.getInteger(vr_mode)
            if k == n:
                break
            if ns_grid:
                # libcosim's grid: integer nanoseconds, each converted to seconds
                t, dt = k * h_ns / 1e9, (k + 1) * h_ns / 1e9 - k * h_ns / 1e9
            else:
                t, dt = k * h, h
            if torque and sequential:
                # the rotor's FMU first, with the motor torque of t_k held; then the armature
                # circuit over the same interval with the rotor's mean speed over it, so that
                # its back-EMF integral is k_t times the angle the rotor turned
                scr.slave.setReal(vr_s_in, [m_out[2]])
                scr.slave.doStep(t, dt)
                theta_next = scr.slave.getReal(vr_s[2:3])[0]
                mot.slave.setReal(vr_m_in, [c_out[0], (theta_next - s_out[2]) / dt])
                mot.slave.doStep(t, dt)
            elif sequential:
                # the rotor's FMU (the motor) first, with the coupling torque of t_k held; then
                # the lead screw with the rotor's angle at t_k and its mean speed over the step
                # (theta_i then moves on the chord of the rotor's angle)
                mot.slave.setReal(vr_m_in, [c_out[0], s_out[0]])
                mot.slave.doStep(t, dt)
                theta_next = mot.slave.getReal(vr_m[2:3])[0]
                scr.slave.setReal(vr_s_in, [rotor[0], (theta_next - rotor[0]) / dt])
                scr.slave.doStep(t, dt)
            else:
                if torque:
                    mot.slave.setReal(vr_m_in, [c_out[0], s_out[3]])
                    scr.slave.setReal(vr_s_in, [m_out[2]])
                    if input_derivatives and k > 0:
                        # the torque extrapolated linearly from the last two communication points
                        scr.slave.setRealInputDerivatives(vr_s_in, [1], [(m_out[2] - rec_m[k - 1, 2]) / h])
                else:
                    mot.slave.setReal(vr_m_in, [c_out[0], s_out[0]])
                    scr.slave.setReal(vr_s_in, rotor)
                    if input_derivatives:
                        scr.slave.setRealInputDerivatives(vr_s_in[:1], [1], rotor[1:2])
                for fmu in (mot, scr):
                    fmu.slave.doStep(t, dt)
            ctl.slave.doStep(t, dt)
        for fmu in (ctl, mot, scr):
            fmu.free()
    finally:
        for u in (u_screw, u_motor, u_ctrl):
            u.cleanup()
    x = rec_s[:, 1]
    out = {
        "t": np.arange(n + 1) * h,
        "h": h,
        "load": load,
        "arrangement": arrangement,
        "master": master,
        "tau_coupling": rec_s[:, 0],
        "x": x,
        "motor_theta": rec_s[:, 2] if torque else rec_m[:, 2],
        "motor_omega": rec_s[:, 3] if torque else rec_m[:, 3],
        "current": rec_m[:, 0],
        "W_motor": rec_m[:, 1],
        "W_screw": rec_s[:, 4] - load * (x - x[0]),
        "voltage": rec_c[:, 0],
        "theta_ref": rec_c[:, 1],
        "mode": rec_i[:, 0],
        "events": rec_i[:, 1],
    }
    p = u_screw.parameters(screw)
    # the lead per radian, r_m tan(lambda) = |lead| / (2 pi) (docs/physics.md §11.1)
    out["x_ref"] = abs(p["lead"]) / (2.0 * np.pi) * out["theta_ref"]
    return out


def power_check(r):
    """Step-averaged power through the motor port: the motor side (its W_shaft) against the lead
    screw side (W_screw). Returns (rms of the difference, rms power, the accumulated energy
    difference at the end, the lead screw side's work)."""
    h = r["h"]
    p_motor = np.diff(r["W_motor"]) / h
    p_screw = np.diff(r["W_screw"]) / h
    err = p_motor - p_screw
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    return rms(err), rms(p_screw), float(r["W_motor"][-1] - r["W_screw"][-1]), float(r["W_screw"][-1])


def sticks_during_move(r, t_from=0.1, t_to=T_MOVE):
    """Number of times the threads stick between t_from and t_to (transitions into mode 0)."""
    t = r["t"][1:]
    into = (r["mode"][1:] == 0) & (r["mode"][:-1] != 0)
    return int(np.sum(into & (t > t_from) & (t < t_to)))


def plot(runs, path):
    """One column per arrangement: motor speed, coupling torque, nut position error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, len(runs), figsize=(10, 6.6), sharex=True, sharey="row", dpi=80)
    for j, r in enumerate(runs):
        t = r["t"]
        e_rms, p_rms, _, _ = power_check(r)
        ax[0, j].plot(t, r["motor_omega"], lw=0.8)
        ax[0, j].set_ylabel("motor speed [rad/s]")
        ax[0, j].set_title(
            f"{r['arrangement']} drive, {r['master']} master:\n"
            f"power mismatch {100 * e_rms / p_rms:.1f} % of the rms power",
            fontsize=10,
        )
        ax[1, j].plot(t, r["tau_coupling"], lw=0.8, color="C1")
        ax[1, j].set_ylabel("τ_coupling [N m]")
        ax[2, j].plot(t, 1e6 * (r["x_ref"] - r["x"]), lw=0.8, color="C2")
        ax[2, j].set_ylabel("nut position error [µm]")
        ax[2, j].set_xlabel("t [s]")
        for a in ax[:, j]:
            a.grid(alpha=0.3)
    fig.suptitle(
        f"Servo axis (DC motor + PID + basic lead screw, k = 100 N m/rad, R = {F_LOAD:g} N, "
        f"set-point {SLOW:g} rad/s), FMU2Slave loops, h = {1e3 * runs[0]['h']:g} ms",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def mismatch_table(fmus, steps=(1e-3, 5e-4, 2.5e-4), omega_set=SLOW):
    """The power mismatch of both arrangements under both masters at each step:
    {(arrangement, master, h): run}."""
    return {(a, m, h): simulate(omega_set, h=h, fmus=fmus, arrangement=a, master=m)
            for a in ARRANGEMENTS for m in MASTERS for h in steps}


SET_POINTS = (1.0, 5.0, 8.0, 10.0, 12.0, 15.0, 20.0, 30.0, 40.0, 50.0, 70.0)  # rad/s


def set_point_sweep(fmus, speeds=SET_POINTS, h=1e-3, t_from=0.3):
    """Sticking at each set-point (the example's arrangement and master): {speed: (number of
    sticks after t_from, fraction of the samples after t_from that are stuck)}."""
    out = {}
    for w in speeds:
        r = simulate(w, h=h, fmus=fmus)
        sel = r["t"] > t_from
        out[w] = (sticks_during_move(r, t_from=t_from, t_to=T_END), float(np.mean(r["mode"][sel] == 0)))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--set-points", action="store_true",
                    help=f"also: sticking after 0.3 s at the set-points {SET_POINTS} rad/s")
    args = ap.parse_args(argv)
    fmus = ensure_fmus(FMU_NAMES)
    t0 = time.perf_counter()
    runs = mismatch_table(fmus)
    print(f"{len(runs)} runs of {T_END} s: {time.perf_counter() - t0:.1f} s")
    print(f"set-point {SLOW:g} rad/s, k = 100 N m/rad, R = {F_LOAD:g} N, {T_END} s")
    print("| arrangement | master | h | rms power mismatch | rms power | mismatch / power "
          "| ratio to the step twice as long | motor speed range | sticks |")
    print("|---|---|---|---|---|---|---|---|---|")
    prev = {}
    for (a, m, h), r in runs.items():
        e_rms, p_rms, _, _ = power_check(r)
        ratio = f"{prev[(a, m)] / e_rms:.2f}" if (a, m) in prev else ""
        w = r["motor_omega"]
        print(f"| {a} | {m} | {1e3 * h:g} ms | {1e3 * e_rms:.2f} mW | {1e3 * p_rms:.1f} mW "
              f"| {100 * e_rms / p_rms:.1f} % | {ratio} | {w.min():.2f} to {w.max():.2f} rad/s "
              f"| {sticks_during_move(r, t_to=T_END)} |")
        prev[(a, m)] = e_rms
    r = runs[("torque", "sequential", 1e-3)]
    sel = r["t"] > 0.3
    e = 1e6 * (r["x_ref"] - r["x"])[sel]
    print(f"torque, 1 ms, after 0.3 s: stuck at {100 * np.mean(r['mode'][sel] == 0):.0f} % of the "
          f"points, position error {e.min():.1f} .. {e.max():.1f} µm, tau_coupling "
          f"{r['tau_coupling'][sel].min():.4f} .. {r['tau_coupling'][sel].max():.4f} N m")
    if args.set_points:
        print("| set-point | sticks in 0.3-0.6 s | stuck after 0.3 s |")
        print("|---|---|---|")
        for w, (n, frac) in set_point_sweep(fmus).items():
            print(f"| {w:g} rad/s | {n} | {100 * frac:.1f} % |")
    if not args.no_plot:
        (HERE / "img").mkdir(exist_ok=True)
        plot([runs[("angle", "jacobi", 1e-3)], runs[("torque", "sequential", 1e-3)]], HERE / "img" / "servo_axis.png")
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
