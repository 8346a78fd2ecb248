"""The servo axis: stick-slip below the stability boundary, none above it, and the energy
exchanged through the coupling consistent to first order in the communication step."""

import fmpy
import numpy as np
import pytest

import servo_axis as S

T_END, T_MOVE = 0.8, 0.7


def test_pythonfmu_fmus_are_valid_fmi2_cosimulation(fmus):
    from fmpy.validation import validate_fmu

    for name in ("DCMotor", "ServoController"):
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


@pytest.fixture(scope="module")
def slow(fmus):
    return S.simulate(S.SLOW, h=1e-3, t_end=T_END, t_move=T_MOVE, fmus=fmus)


def test_low_set_point_sticks_and_slips(slow):
    """Below the boundary (1 rad/s, c_crit = 0.015 > c = 1e-4): a stick-slip limit cycle."""
    n = S.sticks_during_move(slow, t_from=0.1, t_to=T_MOVE)
    assert n >= 4, n
    sel = (slow["t"] > 0.35) & (slow["t"] < T_MOVE)
    assert 0.3 < np.mean(slow["mode"][sel] == 0) < 0.99
    tau = slow["screw_tau_coupling"][sel]
    assert tau.max() - tau.min() > 0.05  # N m: breakaway 0.141, falls to ~0.065 in each slip


def test_high_set_point_slides_steadily(fmus):
    """Above both boundaries (70 rad/s): after the start, no stick during the move."""
    r = S.simulate(S.FAST, h=1e-3, t_end=T_END, t_move=T_MOVE, fmus=fmus)
    assert S.sticks_during_move(r, t_from=0.1, t_to=T_MOVE) == 0
    sel = (r["t"] > 0.4) & (r["t"] < T_MOVE)
    assert np.all(r["mode"][sel] == 1)
    tau = r["screw_tau_coupling"][sel]
    assert tau.max() - tau.min() < 0.01 * tau.mean()


def test_power_exchange_is_first_order_in_the_step(fmus, slow):
    """Step-averaged motor shaft power vs lead screw coupling power: the error halves (or better)
    with the communication step."""
    half = S.simulate(S.SLOW, h=5e-4, t_end=T_END, t_move=T_MOVE, fmus=fmus)
    e1, p1, _, w1 = S.power_check(slow)
    e2, p2, _, w2 = S.power_check(half)
    assert e1 < 0.15 * p1
    assert e1 / e2 > 1.8, (e1, e2)
    assert w1 == pytest.approx(w2, rel=0.02)  # same physics at both steps
