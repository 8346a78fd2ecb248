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


def fine_and_coarse(path, inputs, names):
    """The outputs `names` of the FMU at `path` after 1 s with constant `inputs`: in 1000 steps
    of 1 ms, and in one step of 1 s."""
    from fmus import Unpacked

    u = Unpacked(path)
    try:
        fine, coarse = u.instance("fine"), u.instance("coarse")
        for m in (fine, coarse):
            m.set(inputs)
        for k in range(1000):
            fine.slave.doStep(k * 1e-3, 1e-3)
        coarse.slave.doStep(0.0, 1.0)
        a, b = fine.get(names), coarse.get(names)
        fine.free()
        coarse.free()
    finally:
        u.cleanup()
    return a, b


def test_motor_step_is_exact(fmus):
    """Constant inputs: 1000 steps of 1 ms give the state of one step of 1 s (the matrix
    exponential is exact), and the no-load speed V k_t / (k_t^2 + R b)."""
    a, b = fine_and_coarse(fmus["DCMotor"], {"voltage": 10.0, "tau_load": 0.02},
                           ["theta", "omega", "current", "W_shaft"])
    assert a == pytest.approx(b, rel=1e-9)
    r, k_t, bv = 2.0, 0.05, 1e-5
    omega = (10.0 * k_t - 0.02 * r) / (k_t**2 + r * bv)
    assert a[1] == pytest.approx(omega, rel=1e-8)
    assert a[3] == pytest.approx(0.02 * a[0], rel=1e-12)  # W_shaft = tau_load * theta


def test_electrical_motor_step_is_exact(fmus):
    """The armature circuit alone, constant inputs: 1000 steps of 1 ms give the state of one step
    of 1 s, the current settles at (V - k_t omega)/R and W_shaft is k_t omega times the charge."""
    a, b = fine_and_coarse(fmus["DCMotorElectrical"], {"voltage": 10.0, "omega": 40.0},
                           ["current", "torque", "W_shaft"])
    assert a == pytest.approx(b, rel=1e-9)
    r, l, k_t = 2.0, 1e-3, 0.05
    i_inf = (10.0 - k_t * 40.0) / r
    assert a[0] == pytest.approx(i_inf, rel=1e-12)
    assert a[1] == pytest.approx(k_t * i_inf, rel=1e-12)
    # the charge of 1 s from rest: i_inf (1 s - L/R (1 - e^(-R/L s)))
    assert a[2] == pytest.approx(k_t * 40.0 * i_inf * (1.0 - l / r), rel=1e-9)


# (arrangement, master, h) of the runs below
CASES = [("torque", "sequential", h) for h in (1e-3, 5e-4, 2.5e-4)] + [
    ("torque", "jacobi", 1e-3), ("angle", "jacobi", 1e-3), ("angle", "sequential", 1e-3)]


@pytest.fixture(scope="module")
def runs(fmus):
    """The set-point 1 rad/s, 0.6 s: the example's master (sequential) in torque drive at 1, 0.5
    and 0.25 ms, and for contrast the Jacobi master and the angle arrangement at 1 ms."""
    return {(a, m, h): S.simulate(S.SLOW, h=h, fmus=fmus, arrangement=a, master=m)
            for a, m, h in CASES}


def mismatch(run):
    e_rms, p_rms, _, _ = S.power_check(run)
    return e_rms, p_rms


def test_torque_drive_exchange_is_first_order_and_under_5_percent(runs):
    """The rotor inside the lead screw FMU (torque drive), k = 100, the armature circuit given the
    rotor's mean speed over the step: the work the motor side gives and the work the lead screw
    takes through the port differ, rms over the steps, by less than 5 % of the rms power at
    1 ms, and a first-order exchange halves that difference with the step (factor 2 per halving,
    within 15 %)."""
    e = {h: mismatch(runs[("torque", "sequential", h)]) for h in (1e-3, 5e-4, 2.5e-4)}
    assert e[1e-3][0] < 0.05 * e[1e-3][1], e[1e-3]
    for coarse, fine in ((1e-3, 5e-4), (5e-4, 2.5e-4)):
        assert e[coarse][0] / e[fine][0] == pytest.approx(2.0, rel=0.15), (coarse, e)
    # the energy through the port at the end agrees to the same order between the two sides
    _, _, d_end, w_end = S.power_check(runs[("torque", "sequential", 2.5e-4)])
    assert abs(d_end) < 0.01 * abs(w_end), (d_end, w_end)


def test_instantaneous_rotor_speed_aliases(runs):
    """The Jacobi master hands the armature circuit the rotor speed of t_k, held over the step,
    while the rotor rings on the coupling at sqrt(k/J_m) = 1414 rad/s (omega h = 1.4 at 1 ms)
    inside the lead screw FMU: its back-EMF work misses the work the rotor takes, several times
    the mismatch of the mean speed; the angle arrangement, with that mode across the exchange,
    is worse still."""
    seq, p_seq = mismatch(runs[("torque", "sequential", 1e-3)])
    jac, p_jac = mismatch(runs[("torque", "jacobi", 1e-3)])
    ang, p_ang = mismatch(runs[("angle", "jacobi", 1e-3)])
    assert jac / p_jac > 3.0 * seq / p_seq, (jac / p_jac, seq / p_seq)
    assert ang / p_ang > 2.0 * jac / p_jac, (ang / p_ang, jac / p_jac)
    w = runs[("torque", "sequential", 1e-3)]["motor_omega"]
    wa = runs[("angle", "jacobi", 1e-3)]["motor_omega"]
    assert w.max() - w.min() < wa.max() - wa.min()


def test_angle_drive_exchange_rings_at_k_100(runs):
    """For contrast, the rotor in the motor FMU and the stiff coupling in the lead screw FMU: the
    mode sqrt(k/J) h = 1.4 at 1 ms is not resolved by the exchange, whichever master; the
    mismatch is of the order of the power itself and the motor speed rings far around its
    set-point."""
    for m in ("jacobi", "sequential"):
        e1, p1 = mismatch(runs[("angle", m, 1e-3)])
        assert e1 > 0.5 * p1, (m, e1, p1)
    w = runs[("angle", "jacobi", 1e-3)]["motor_omega"]
    assert w.max() - w.min() > 5.0, (w.min(), w.max())


def test_low_set_point_sticks_and_slips(runs):
    """At 1 rad/s (below the stability boundary at the default c) the nut sticks and slips."""
    r = runs[("torque", "sequential", 1e-3)]
    assert S.sticks_during_move(r, t_from=0.1, t_to=S.T_END) >= 3
    sel = r["t"] > 0.3
    assert 0.2 < np.mean(r["mode"][sel] == 0) < 0.99


def test_set_points_against_the_stability_boundaries(fmus):
    """The servo axis runs on k = 100, the stability map on k = 1: the linear boundary c_crit(omega)
    does not depend on k, the breakaway estimate does (examples/stability.md). At the default c,
    1 rad/s is below both (at k = 100) and the axis sticks and slips; 20 and 70 rad/s are above
    both and the axis slides once the move is under way."""
    import stability_map as M
    from fmus import Unpacked

    u = Unpacked(fmus["LeadScrewBasic"])
    try:
        p = M.parameters(u, {**M.PARAMS, "k": 100.0})
    finally:
        u.cleanup()
    c = p["c"]
    assert M.c_critical(p, S.SLOW) > c and M.restick_linear(p, S.SLOW)
    for w in (20.0, S.FAST):
        assert M.c_critical(p, w) < c and not M.restick_linear(p, w), w
    sweep = S.set_point_sweep(fmus, speeds=(S.SLOW, 20.0, S.FAST))
    assert sweep[S.SLOW][0] >= 3, sweep
    assert sweep[20.0] == (0, 0.0) and sweep[S.FAST] == (0, 0.0), sweep
