"""Model Exchange in the masters that others write (me_masters.py): forward Euler at a fixed step
with the indicators' signs compared only between steps, and CVODE re-initialised only where the
FMU says the states changed. Every model, the speed and the torque drive, right- and left-hand
lead, the stick-slip scenario of the default experiment; the references are the FMU's own
Co-Simulation (DOP853 with located events) at a tight tolerance.

- Euler at the steps a user tries first (1e-5, 5e-6, 2.5e-6 s) runs every model to the end: the
  FMU finds a mode for every state such a master hands it, past slip stops, flank changes,
  contacts and stops. At these steps Euler itself is unstable for the lightly damped compliant
  modes of some models (a thread contact of k_c = 1e8 N/m with c_c = 100 N s/m gains energy
  under forward Euler for steps above about 1e-6 s), so the physics it produces there is the
  master's; at steps inside its stability region (5e-7, 2.5e-7, 1.25e-7 s) its error and the
  energy balance fall linearly with the step, as the order of the method says.
- CVODE finds the same events as Co-Simulation and the same screw angle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fmuhelp import ANTIBACKLASH, MODELS, demo_start_values
from me_masters import co_simulation, cvode, euler

DRIVES = {"speed": 2, "torque": 3}
HANDS = {"right": 0.002, "left": -0.002}
CASES = [(m, d, h) for m in MODELS for d in DRIVES for h in HANDS]
STOP = 0.05  # the default experiment


def start(identifier: str, drive: str, hand: str) -> dict:
    """The stick-slip scenario with the drive and the hand; the torque drive's motor gives
    0.1 N m (its rotor starts at omega_in)."""
    sv = demo_start_values(identifier) | {"drive": DRIVES[drive], "lead": HANDS[hand]}
    if drive == "torque":
        sv["tau_motor"] = 0.1
    return sv


def balance(run) -> float:
    """|W_input − (E_stored − E_stored(0)) − E_dissipated| / |W_input| at the end (§8.4)."""
    f = run.final
    w = f["W_input"]
    return abs(w - (f["E_stored"] - f["E0"]) - f["E_dissipated"]) / abs(w)


@pytest.mark.parametrize("identifier,drive,hand", CASES)
def test_euler_at_a_users_steps_runs_to_the_end(identifier, drive, hand):
    """Forward Euler over the default experiment at 1e-5, 5e-6 and 2.5e-6 s: no error, the
    outputs finite, the events counted. (Before the mode decision took the master's state as it
    is, ThreadCompliance, Backlash and ThreadSupportCompliance stopped with "no consistent
    friction mode" at 1e-5 s, and Basic slipped back to -700 rad/s and then returned NaN.)"""
    sv = start(identifier, drive, hand)
    for h in (1e-5, 5e-6, 2.5e-6):
        run = euler(identifier, sv, h, STOP, 1e-3)
        assert len(run.times) == 51
        assert all(math.isfinite(v) for v in run.final.values()), run.final
        assert np.all(np.isfinite(run.theta))


# steps inside forward Euler's stability region for every model, and a horizon with events in
# every model that moves: 2 ms; the antibacklash nut breaks away at 9.9 ms in the speed drive,
# so it runs 12 ms there at twice the steps (its torque drive holds it stuck, which Euler must
# reproduce exactly)
FINE = (5e-7, 2.5e-7, 1.25e-7)


def horizon_and_steps(identifier: str, drive: str) -> tuple[float, tuple]:
    if identifier == ANTIBACKLASH and drive == "speed":
        return 0.012, (1e-6, 5e-7, 2.5e-7)
    return 0.002, FINE


@pytest.mark.parametrize("identifier,drive,hand", CASES)
def test_euler_converges_linearly_with_the_energy_balance(identifier, drive, hand):
    """Inside Euler's stability region the master's error in θ (max over the horizon, against
    Co-Simulation at rtol 1e-11) and the energy balance at its end fall by 4 when the step falls
    by 4: first order, events and all (measured: ratios 3.9 to 4.2 in θ, 4.0 to 4.1 in the
    balance, over the 28 cases)."""
    sv = start(identifier, drive, hand)
    horizon, steps = horizon_and_steps(identifier, drive)
    ref = co_simulation(identifier, sv, 1e-11, horizon, 1e-5)
    errors, balances = [], []
    for h in steps:
        run = euler(identifier, sv, h, horizon, 1e-5)
        errors.append(np.max(np.abs(run.theta - ref.theta)))
        balances.append(balance(run))
    if errors[0] == 0.0:
        # held stuck from the start, as in Co-Simulation: nothing moves in either
        assert errors == [0.0, 0.0, 0.0] and ref.final["events"] == 0
    else:
        assert errors[0] / errors[2] > 3.0, errors
        assert errors[0] / errors[1] > 1.6 and errors[1] / errors[2] > 1.6, errors
    assert balances[0] / balances[2] > 3.0, balances
    assert balances[0] / balances[1] > 1.6 and balances[1] / balances[2] > 1.6, balances


@pytest.mark.parametrize("identifier,drive,hand", CASES)
def test_cvode_re_initialised_only_when_told_agrees_with_co_simulation(identifier, drive, hand):
    """CVODE (BDF) with the indicators as root functions, re-initialised only where
    fmi2NewDiscreteStates says the states changed (which the FMU says at every change of the
    mode, where the derivatives jump): the same number of events as Co-Simulation, every
    located event handled, and θ within 1e-7 rad at every 0.1 ms (speed drive, rtol 1e-10;
    measured at most 1.1e-8 rad). The torque drive's rotor is an undamped oscillation of
    1414 rad/s on the coupling, whose phase BDF carries less accurately: there CVODE runs at
    rtol 1e-12 and agrees to 1e-6 rad (measured at most 7.3e-7, Backlash with a left hand, where
    CVODE still converges: 3.3e-5 at rtol 1e-10; the Co-Simulation reference moves by 1.7e-9
    between rtol 1e-10 and 1e-12)."""
    sv = start(identifier, drive, hand)
    rtol, bound = (1e-10, 1e-7) if drive == "speed" else (1e-12, 1e-6)
    ref = co_simulation(identifier, sv, rtol, STOP, 1e-4)
    run = cvode(identifier, sv, rtol, STOP, 1e-4)
    assert run.final["events"] == ref.final["events"]
    assert run.reinits >= run.final["events"] and run.state_events >= run.final["events"]
    assert np.max(np.abs(run.theta - ref.theta)) < bound
