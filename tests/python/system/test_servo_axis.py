"""The servo axis on the book's coupling k = 100: with the rotor inside the lead screw FMU (torque
drive) the exchange through the motor port is stable and first order in the communication step;
with the rotor in the motor FMU (angle drive) it is not. And the motor FMUs themselves."""

import fmpy
import numpy as np
import pytest

import servo_axis as S

def test_pythonfmu_fmus_are_valid_fmi2_cosimulation(fmus):
    from fmpy.validation import validate_fmu

    for name in ("DCMotor", "DCMotorElectrical", "ServoController"):
        assert validate_fmu(str(fmus[name])) == [], name
        md = fmpy.read_model_description(str(fmus[name]))
        assert md.fmiVersion == "2.0" and md.coSimulation is not None, name


def test_motor_step_is_exact(fmus):
    """Constant inputs: 1000 steps of 1 ms give the state of one step of 1 s (the matrix
    exponential is exact), and the no-load speed V k_t / (k_t^2 + R b)."""
    from fmus import Unpacked

    u = Unpacked(fmus["DCMotor"])
    names = ["theta", "omega", "current", "W_shaft"]
    try:
        fine, coarse = u.instance("fine"), u.instance("coarse")
        for m in (fine, coarse):
            m.set({"voltage": 10.0, "tau_load": 0.02})
        for k in range(1000):
            fine.slave.doStep(k * 1e-3, 1e-3)
        coarse.slave.doStep(0.0, 1.0)
        a, b = fine.get(names), coarse.get(names)
        fine.free()
        coarse.free()
    finally:
        u.cleanup()
    assert a == pytest.approx(b, rel=1e-9)
    r, k_t, bv = 2.0, 0.05, 1e-5
    omega = (10.0 * k_t - 0.02 * r) / (k_t**2 + r * bv)
    assert a[1] == pytest.approx(omega, rel=1e-8)
    assert a[3] == pytest.approx(0.02 * a[0], rel=1e-12)  # W_shaft = tau_load * theta


def test_electrical_motor_step_is_exact(fmus):
    """The armature circuit alone, constant inputs: 1000 steps of 1 ms give the state of one step
    of 1 s, the current settles at (V - k_t omega)/R and W_shaft is k_t omega times the charge."""
    from fmus import Unpacked

    u = Unpacked(fmus["DCMotorElectrical"])
    names = ["current", "torque", "W_shaft"]
    try:
        fine, coarse = u.instance("fine"), u.instance("coarse")
        for m in (fine, coarse):
            m.set({"voltage": 10.0, "omega": 40.0})
        for k in range(1000):
            fine.slave.doStep(k * 1e-3, 1e-3)
        coarse.slave.doStep(0.0, 1.0)
        a, b = fine.get(names), coarse.get(names)
        fine.free()
        coarse.free()
    finally:
        u.cleanup()
    assert a == pytest.approx(b, rel=1e-9)
    r, l, k_t = 2.0, 1e-3, 0.05
    i_inf = (10.0 - k_t * 40.0) / r
    assert a[0] == pytest.approx(i_inf, rel=1e-12)
    assert a[1] == pytest.approx(k_t * i_inf, rel=1e-12)
    # the charge of 1 s from rest: i_inf (1 s - L/R (1 - e^(-R/L s)))
    assert a[2] == pytest.approx(k_t * 40.0 * i_inf * (1.0 - l / r), rel=1e-9)


@pytest.fixture(scope="module")
def runs(fmus):
    """Both arrangements at 1 and 0.5 ms, the set-point 1 rad/s, 0.6 s."""
    return {(a, h): S.simulate(S.SLOW, h=h, fmus=fmus, arrangement=a)
            for a in S.ARRANGEMENTS for h in (1e-3, 5e-4)}


def test_torque_drive_exchange_beats_the_angle_drive(runs):
    """The rotor inside the lead screw FMU (torque drive), k = 100: the power mismatch through the
    motor port is under a quarter of the angle arrangement's at 1 ms, falls with the step, and
    the motor speed swings less."""
    e1, p1, _, w1 = S.power_check(runs[("torque", 1e-3)])
    e2, p2, _, w2 = S.power_check(runs[("torque", 5e-4)])
    ea, pa, _, _ = S.power_check(runs[("angle", 1e-3)])
    assert e1 / p1 < 0.25 * ea / pa, (e1 / p1, ea / pa)
    assert e2 / p2 < e1 / p1, (e1 / p1, e2 / p2)
    assert w1 == pytest.approx(w2, rel=0.05)  # same physics at both steps
    w = runs[("torque", 1e-3)]["motor_omega"]
    wa = runs[("angle", 1e-3)]["motor_omega"]
    assert w.max() - w.min() < wa.max() - wa.min()


def test_angle_drive_exchange_rings_at_k_100(runs):
    """For contrast, the rotor in the motor FMU and the stiff coupling in the lead screw FMU: the
    mode sqrt(k/J) h = 1.4 at 1 ms is not resolved by the exchange; the mismatch is of the order
    of the power itself and the motor speed rings far around its set-point."""
    e1, p1, _, _ = S.power_check(runs[("angle", 1e-3)])
    assert e1 > 0.5 * p1, (e1, p1)
    w = runs[("angle", 1e-3)]["motor_omega"]
    assert w.max() - w.min() > 5.0, (w.min(), w.max())


def test_low_set_point_sticks_and_slips(runs):
    """At 1 rad/s (below the stability boundary at the default c) the nut sticks and slips."""
    r = runs[("torque", 1e-3)]
    assert S.sticks_during_move(r, t_from=0.1, t_to=S.T_END) >= 3
    sel = r["t"] > 0.3
    assert 0.2 < np.mean(r["mode"][sel] == 0) < 0.99
