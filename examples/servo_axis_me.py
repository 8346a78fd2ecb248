"""Servo axis in one ODE: the lead screw's Model Exchange FMU and the DC motor integrated together.

    venv/bin/python examples/servo_axis_me.py [--no-plot]

The system of `servo_axis.py` (DC motor, digital PID controller, basic lead screw, the book's
coupling k = 100 N m/rad), with no co-simulation exchange between the motor and the screw: one
integrator (fmpy's CVODE, BDF with root finding) advances the lead screw FMU's continuous states
(through `FMU2Model`, drive = angle) and the motor's armature current, angle and speed together,

    L di/dt = V - R i - k_t omega_m
    J d(omega_m)/dt = k_t i - b omega_m - tau_coupling(theta_m, omega_m, screw states)

setting the screw's inputs theta_in = theta_m, omega_in = omega_m at every evaluation. The FMU's
event indicators are CVODE's root functions; at a root the master enters event mode and lets
`fmi2NewDiscreteStates` decide the new mode (stick, breakaway, flank), then restarts CVODE. The
controller is the same digital controller FMU as in `servo_axis.py`, sampled every h: the voltage
is held between samples, and CVODE restarts at each sample, where the voltage jumps.

The whole system's energy balance checks the result: the electrical energy in (integral of V i)
equals the armature's resistive loss and magnetic energy, the rotor's kinetic energy and viscous
loss, and the work through the motor port, which the screw FMU counts in W_input (less the
load's work) and itself balances against its stored energy and friction loss (docs/physics.md
§8). In the co-simulation arrangements the same balance carries the exchange's error.
"""

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmus import Unpacked, ensure_fmus  # noqa: E402
from servo_axis import F_LOAD, MOTOR, SLOW, T_END, T_MOVE  # noqa: E402

HERE = Path(__file__).resolve().parent
FMU_NAMES = ("LeadScrewBasic", "ServoController")
# motor states after the screw's: armature current, rotor angle and speed, and the integrals of
# the electrical power V i, the resistive loss R i^2 and the viscous loss b omega^2
# the co-simulation loops started as the one ODE is: the rotor at rest (in the torque drive
# omega_in is the rotor's initial speed, docs/physics.md §3.9)
AT_REST = {"omega_in": 0.0}
MOTOR_STATES = ("current", "theta_m", "omega_m", "E_electric", "E_resistance", "E_viscous")


class ServoODE:
    """The screw's Model Exchange FMU and the motor as one ODE for fmpy's CVodeSolver: the
    callbacks take and fill C arrays of the combined state vector [screw states, motor states]."""

    def __init__(self, model, md, motor):
        from ctypes import POINTER, c_double, cast

        self._cast = cast
        self.m = model
        self.nx = md.numberOfContinuousStates
        self.nz = md.numberOfEventIndicators
        self.n = self.nx + len(MOTOR_STATES)
        self.motor = motor
        self.voltage = 0.0
        self.rhs_evaluations = 0
        vr = {v.name: v.valueReference for v in md.modelVariables}
        self.vr_in = [vr["theta_in"], vr["omega_in"]]
        self.vr_tau = [vr["tau_coupling"]]
        self.y = np.zeros(self.n)
        self._dp = POINTER(c_double)
        self._ptr = lambda p, n: np.ctypeslib.as_array(cast(p, POINTER(c_double)), (n,))

    def set_time(self, t):
        self.m.setTime(t)

    def _apply(self, y):
        """Sets the screw's inputs from the motor's angle and speed, and its states."""
        self.y[:] = y
        s = self.nx
        self.m.setReal(self.vr_in, [y[s + 1], y[s + 2]])
        self.m.setContinuousStates(self.y[: self.nx].ctypes.data_as(self._dp), self.nx)

    def set_x(self, p, n):
        self._apply(self._ptr(p, n))

    def get_x(self, p, n):
        # the screw's states as the FMU holds them (after an event they may have been projected)
        x = np.empty(self.nx)
        self.m.getContinuousStates(x.ctypes.data_as(self._dp), self.nx)
        self.y[: self.nx] = x
        self._ptr(p, n)[:] = self.y

    def get_nominals(self, p, n):
        x = np.empty(self.nx)
        self.m.getNominalsOfContinuousStates(x.ctypes.data_as(self._dp), self.nx)
        # current 1 A, angle 1 rad, speed 1 rad/s, energies 1 mJ
        self._ptr(p, n)[:] = np.concatenate([x, [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3]])

    def get_dx(self, p, n):
        s, mo = self.nx, self.motor
        self.rhs_evaluations += 1
        dx = np.empty(self.nx)
        self.m.getDerivatives(dx.ctypes.data_as(self._dp), self.nx)
        tau = self.m.getReal(self.vr_tau)[0]
        i, omega, v = self.y[s], self.y[s + 2], self.voltage
        out = self._ptr(p, n)
        out[: self.nx] = dx
        out[s] = (v - mo["R"] * i - mo["k_t"] * omega) / mo["L"]
        out[s + 1] = omega
        out[s + 2] = (mo["k_t"] * i - mo["b"] * omega - tau) / mo["J"]
        out[s + 3] = v * i
        out[s + 4] = mo["R"] * i * i
        out[s + 5] = mo["b"] * omega * omega

    def get_z(self, p, nz):
        self.m.getEventIndicators(self._cast(p, self._dp), nz)

    def event_iteration(self, enter=True):
        """Event mode (entered here unless `enter` is false, as after initialization): the FMU
        decides the mode until it needs no further iteration, then continuous-time mode."""
        if enter:
            self.m.enterEventMode()
        needed, terminate = True, False
        while needed and not terminate:
            needed, terminate, *_ = self.m.newDiscreteStates()
        if terminate:
            raise RuntimeError("the lead screw FMU asked to terminate in event mode")
        self.m.enterContinuousTimeMode()


class _NoInput:
    """fmpy's solver applies the master's input signals at each root-function call: none here."""

    @staticmethod
    def apply(t, **_):
        pass


def simulate_me(omega_set=SLOW, h=1e-3, t_end=T_END, t_move=T_MOVE, rtol=1e-9, fmus=None,
                load=F_LOAD, motor=MOTOR, screw=None):
    """Runs the system in one ODE; returns a dict of arrays sampled at the controller's samples
    (every h): `t`, `motor_theta`, `motor_omega`, `current`, `tau_coupling`, `x`, `x_ref`,
    `voltage`, `mode`, `events`, the screw's `W_input`, `E_stored`, `E_dissipated`, the motor's
    energy integrals, and `balance` (the whole system's energy balance, J), `rhs_evaluations`."""
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.sundials import CVodeSolver

    paths = fmus or ensure_fmus(FMU_NAMES)
    u_screw = Unpacked(paths["LeadScrewBasic"])
    u_ctrl = Unpacked(paths["ServoController"])
    md = u_screw.md
    names = ["x", "tau_coupling", "W_input", "E_stored", "E_dissipated"]
    try:
        m = FMU2Model(guid=md.guid, unzipDirectory=u_screw.unzipdir,
                      modelIdentifier=md.modelExchange.modelIdentifier, instanceName="screw")
        m.instantiate()
        m.setupExperiment(tolerance=rtol, startTime=0.0)
        # the coupling's motor end at rest at angle 0 (the motor's initial state)
        start = {"drive": 1, "theta_in": 0.0, "omega_in": 0.0, "F_load": load, **(screw or {})}
        reals = {k: v for k, v in start.items() if u_screw.types[k] == "Real"}
        ints = {k: v for k, v in start.items() if u_screw.types[k] != "Real"}
        m.setReal([u_screw.vr[k] for k in reals], list(reals.values()))
        m.setInteger([u_screw.vr[k] for k in ints], [int(v) for v in ints.values()])
        m.enterInitializationMode()
        m.exitInitializationMode()
        ode = ServoODE(m, md, motor)
        # fmi2ExitInitializationMode left the FMU in event mode
        ode.event_iteration(enter=False)

        ctl = FMU2Slave(guid=u_ctrl.md.guid, unzipDirectory=u_ctrl.unzipdir,
                        modelIdentifier=u_ctrl.md.coSimulation.modelIdentifier,
                        instanceName="controller")
        ctl.instantiate()
        ctl.setupExperiment(startTime=0.0)
        ctl.setReal(
            [u_ctrl.vr["omega_set"], u_ctrl.vr["theta_move"]], [omega_set, omega_set * t_move]
        )
        ctl.enterInitializationMode()
        ctl.exitInitializationMode()
        vr_c_in = [u_ctrl.vr["theta_m"], u_ctrl.vr["omega_m"]]
        vr_c_out = [u_ctrl.vr["voltage"], u_ctrl.vr["theta_ref"]]
        vr_out = [u_screw.vr[k] for k in names]
        vr_mode = [u_screw.vr["mode"], u_screw.vr["events"]]

        # the motor at rest, at the screw's input angle
        y0 = np.zeros(ode.n)
        ode.get_x(y0.ctypes.data, ode.n)
        ode._apply(y0)
        solver = CVodeSolver(
            nx=ode.n, nz=ode.nz, get_x=ode.get_x, set_x=ode.set_x, get_dx=ode.get_dx,
            get_z=ode.get_z, get_nominals=ode.get_nominals, set_time=ode.set_time,
            input=_NoInput, startTime=0.0, maxStep=h, relativeTolerance=rtol, maxNumSteps=100_000,
        )
        n = int(round(t_end / h))
        rec = np.empty((n + 1, 2 + len(names) + len(MOTOR_STATES)))
        rec_i = np.empty((n + 1, 2), dtype=int)
        s = ode.nx
        t, events = 0.0, 0
        for k in range(n + 1):
            # a controller sample: measure, command, hold the voltage over the next h
            m.setTime(t)
            ode._apply(ode.y)
            ctl.setReal(vr_c_in, [ode.y[s + 1], ode.y[s + 2]])
            v, theta_ref = ctl.getReal(vr_c_out)
            rec[k, :2] = v, theta_ref
            rec[k, 2 : 2 + len(names)] = m.getReal(vr_out)
            rec[k, 2 + len(names) :] = ode.y[s:]
            rec_i[k] = m.getInteger(vr_mode)
            if k == n:
                break
            ctl.doStep(t, h)
            ode.voltage = v
            solver.reset(t)
            t_next = (k + 1) * h
            while True:
                state_event, _, t = solver.step(t, t_next)
                m.setTime(t)
                ode._apply(ode.y)
                step_event, terminate = m.completedIntegratorStep()
                if terminate:
                    raise RuntimeError(f"the lead screw FMU asked to terminate at t = {t}")
                if not (state_event or step_event):
                    break
                events += 1
                ode.event_iteration()
                ode.get_x(y0.ctypes.data, ode.n)
                solver.reset(t)
            t = t_next
        del solver
        ctl.terminate()
        ctl.freeInstance()
        m.terminate()
        m.freeInstance()
    finally:
        u_screw.cleanup()
        u_ctrl.cleanup()
    col = {k: rec[:, 2 + j] for j, k in enumerate(names)}
    mot = {k: rec[:, 2 + len(names) + j] for j, k in enumerate(MOTOR_STATES)}
    x = col["x"]
    p = u_screw.parameters({"F_load": load, **(screw or {})})
    # kinetic and magnetic energy of the motor, and the work through the motor port
    e_motor = 0.5 * motor["L"] * mot["current"] ** 2 + 0.5 * motor["J"] * mot["omega_m"] ** 2
    w_port = col["W_input"] - load * (x - x[0])
    balance = (mot["E_electric"] - mot["E_resistance"] - mot["E_viscous"]
               - (e_motor - e_motor[0]) - w_port)
    return {
        "t": np.arange(n + 1) * h,
        "h": h,
        "load": load,
        "arrangement": "model exchange",
        "voltage": rec[:, 0],
        "theta_ref": rec[:, 1],
        "x_ref": abs(p["lead"]) / (2.0 * np.pi) * rec[:, 1],
        "x": x,
        "tau_coupling": col["tau_coupling"],
        "W_input": col["W_input"],
        "E_stored": col["E_stored"],
        "E_dissipated": col["E_dissipated"],
        "W_screw": w_port,
        "motor_theta": mot["theta_m"],
        "motor_omega": mot["omega_m"],
        "current": mot["current"],
        "E_electric": mot["E_electric"],
        "balance": balance,
        "mode": rec_i[:, 0],
        "events": rec_i[:, 1],
        "state_events": events,
        "rhs_evaluations": ode.rhs_evaluations,
    }


def compare(fmus, h=1e-3):
    """The one-ODE run against the co-simulation loops of `servo_axis.py` (both arrangements)
    at the same controller sampling h: {name: (run, wall seconds)}."""
    from servo_axis import simulate

    out = {}
    for name, run in (
        ("model exchange", lambda: simulate_me(h=h, fmus=fmus)),
        ("co-simulation, torque drive", lambda: simulate(SLOW, h=h, fmus=fmus, arrangement="torque",
                                                          screw=AT_REST)),
        ("co-simulation, angle drive", lambda: simulate(SLOW, h=h, fmus=fmus, arrangement="angle",
                                                         screw=AT_REST)),
    ):
        t0 = time.perf_counter()
        r = run()
        out[name] = (r, time.perf_counter() - t0)
    return out


def port_mismatch(r):
    """rms over the samples of the step-averaged power the motor side gives minus the power the
    screw takes through the port, and the rms of the latter (W)."""
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    if "balance" in r:
        err = np.diff(r["balance"]) / r["h"]
    else:
        err = np.diff(r["W_motor"] - r["W_screw"]) / r["h"]
    return rms(err), rms(np.diff(r["W_screw"]) / r["h"])


def plot(runs, path):
    """Motor speed, coupling torque and nut position error of each run, overlaid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(8, 6.6), sharex=True, dpi=80)
    for name, (r, _) in runs.items():
        lw = 1.4 if name == "model exchange" else 0.7
        ax[0].plot(r["t"], r["motor_omega"], lw=lw, label=name)
        ax[1].plot(r["t"], r["tau_coupling"], lw=lw)
        ax[2].plot(r["t"], 1e6 * (r["x_ref"] - r["x"]), lw=lw)
    ax[0].set_ylabel("motor speed [rad/s]")
    ax[1].set_ylabel("τ_coupling [N m]")
    ax[2].set_ylabel("nut position error [µm]")
    ax[2].set_xlabel("t [s]")
    ax[0].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    r = next(iter(runs.values()))[0]
    fig.suptitle(
        f"Servo axis, k = 100 N m/rad, R = {F_LOAD:g} N, set-point {SLOW:g} rad/s, controller "
        f"every {1e3 * r['h']:g} ms:\none ODE (Model Exchange) against the co-simulation loops of the "
        "same system",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    fmus = ensure_fmus(FMU_NAMES + ("DCMotor", "DCMotorElectrical"))
    runs = compare(fmus)
    r, wall = runs["model exchange"]
    print(f"k = 100 N m/rad, set-point {SLOW:g} rad/s, R = {F_LOAD:g} N, {T_END} s, controller "
          f"every {1e3 * r['h']:g} ms")
    print(f"model exchange: {r['rhs_evaluations']} right-hand sides, {r['state_events']} state "
          f"events, {r['events'][-1]} mode changes; energy balance of the whole system: max "
          f"|error| {np.max(np.abs(r['balance'])):.2e} J of {r['E_electric'][-1]:.4f} J in")
    print("| run | wall time | rms port power mismatch | rms port power | mismatch / power "
          "| max abs(x - x_ME) | max abs(theta_m - theta_m,ME) | mode changes |")
    print("|---|---|---|---|---|---|---|---|")
    for name, (q, w) in runs.items():
        e, p = port_mismatch(q)
        print(f"| {name} | {w:.1f} s | {1e3 * e:.3g} mW | {1e3 * p:.1f} mW | {100 * e / p:.2g} % "
              f"| {1e6 * np.max(np.abs(q['x'] - r['x'])):.2f} µm "
              f"| {np.max(np.abs(q['motor_theta'] - r['motor_theta'])):.3f} rad "
              f"| {q['events'][-1]} |")
    if not args.no_plot:
        (HERE / "img").mkdir(exist_ok=True)
        plot(runs, HERE / "img" / "servo_axis_me.png")
        print(f"wrote {HERE / 'img' / 'servo_axis_me.png'}")


if __name__ == "__main__":
    main()
    # the pythonfmu controller's library destructor (see servo_axis.py)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
