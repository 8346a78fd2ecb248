"""The servo axis in one ODE (examples/servo_axis_me.py): the lead screw's Model Exchange FMU and
the DC motor integrated together by CVODE, at the book's coupling k = 100 N m/rad, against the
whole system's energy balance and against the co-simulation loop of examples/servo_axis.py,
whose exchange error vanishes as its step does."""

import numpy as np
import pytest

STEPS = (1e-3, 5e-4, 2.5e-4)
RTOL = 1e-9


@pytest.fixture(scope="module")
def runs(fmus):
    from servo_axis import SLOW, simulate
    from servo_axis_me import AT_REST, simulate_me

    return {
        h: (simulate_me(h=h, fmus=fmus, rtol=RTOL),
            simulate(SLOW, h=h, fmus=fmus, arrangement="torque", screw=AT_REST))
        for h in STEPS
    }


def test_one_ode_keeps_the_whole_systems_energy_balance(runs):
    """Electrical energy in = resistive loss + magnetic and rotor energy + viscous loss + the work
    through the motor port (the screw's W_input less the load's work), and the screw's own
    W_input = Delta E_stored + E_dissipated (docs/physics.md §8). CVODE holds each step's local
    error to rtol; over the run's ~1000 restarts (every controller sample and every event) the
    integrals may drift by 1000 rtol of the energy (measured: 1.2e-9 J of 4.2 J at 1 ms)."""
    for h, (me, _) in runs.items():
        e_in = me["E_electric"][-1]
        assert e_in > 1.0, "the motor does work"
        assert np.max(np.abs(me["balance"])) < 1000 * RTOL * e_in, h
        screw = me["W_input"] - (me["E_stored"] - me["E_stored"][0]) - me["E_dissipated"]
        assert np.max(np.abs(screw)) < 1000 * RTOL * np.max(np.abs(me["W_input"])), h
        assert me["events"][-1] > 100, "the axis sticks and slips"


def test_one_ode_has_no_exchange_error_where_co_simulation_has(runs):
    """The port's power balance, step by step: in one ODE the motor gives exactly what the screw
    takes (the mismatch is CVODE's error, below 1e-6 of the rms power; measured 1.7e-7); the
    co-simulation loop at 1 ms misses it by more than 1 % of the rms power."""
    from servo_axis_me import port_mismatch

    me, cs = runs[1e-3]
    e, p = port_mismatch(me)
    assert e < 1e-6 * p
    e_cs, p_cs = port_mismatch(cs)
    assert e_cs > 1e-2 * p_cs


def test_co_simulation_converges_to_the_one_ode_result(runs):
    """With the controller sampled at the same h, the co-simulation loop differs from the one-ODE
    run only by its exchange error, which vanishes with h: the nut position and the motor angle
    approach the one-ODE ones at every halving of the step, at least as fast as first order
    asks, 1.5x per halving (measured with the sequential master: x 16x and 2.0x, theta_m 40x and
    3.9x), and at 0.25 ms the nut is within 5 % of the move's position error range. Both start
    from rest."""
    dx, dth = [], []
    for h in STEPS:
        me, cs = runs[h]
        dx.append(np.max(np.abs(cs["x"] - me["x"])))
        dth.append(np.max(np.abs(cs["motor_theta"] - me["motor_theta"])))
    for d in (dx, dth):
        assert d[0] > 1.5 * d[1] > 2.25 * d[2], d
    me = runs[STEPS[-1]][0]
    assert dx[-1] < 0.05 * np.ptp(me["x_ref"] - me["x"])
