"""Model Exchange: every model integrated by fmpy's CVODE with state events against the
Co-Simulation result of the same FMU (two integrators that share nothing but the model: DOP853
with its own event location inside the FMU, BDF with CVODE's root finding outside), the energy
balance of docs/physics.md §8 through the Model Exchange states, and the errors of the
Co-Simulation step."""

from __future__ import annotations

import re

import fmpy
import numpy as np
import pytest

from fmuhelp import ANTIBACKLASH, MODELS, LogCapture, demo_start_values, fmu_path

STOP = 0.05
OUT = ["theta", "omega", "E_dissipated", "W_input", "E_stored", "events"]
# CVODE's tolerance: BDF at rtol 1e-10 with absolute tolerances nominal * rtol (fmpy); the
# Co-Simulation side runs at the same relative tolerance
RTOL = 1e-10


def run(identifier: str, fmi_type: str, start_values=None, **kw):
    return fmpy.simulate_fmu(
        str(fmu_path(identifier)),
        fmi_type=fmi_type,
        stop_time=STOP,
        output_interval=1e-4,
        start_values=start_values or demo_start_values(identifier),
        relative_tolerance=RTOL,
        output=OUT,
        **kw,
    )


@pytest.mark.parametrize("identifier", MODELS)
def test_model_exchange_agrees_with_co_simulation(identifier):
    """The stick-slip demonstration: the same events, and the screw angle within 1e-8 rad
    over 0.05 s (measured: at most 9e-9 rad, Antibacklash; 1e-10 to 1.3e-9 rad for the others),
    which is what the two integrators' local errors at rtol 1e-10, accumulated over the
    hundreds of located events, explain."""
    cs = run(identifier, "CoSimulation")
    me = run(identifier, "ModelExchange")
    assert cs["events"][-1] > 5, "the scenario sticks and slips"
    assert me["events"][-1] == cs["events"][-1]
    theta_me = np.interp(cs["time"], me["time"], me["theta"])
    assert np.max(np.abs(theta_me - cs["theta"])) < 1e-8
    # energy balance (§8) with the energies as continuous states of the master's integrator:
    # CVODE controls the local error of each step to rtol, so over its ~1000 steps the
    # integrals of the powers may drift by 1000 rtol of the work (measured: 2.8e-8 of it,
    # Basic)
    e0 = me["E_stored"][0]
    balance = me["W_input"] - me["E_dissipated"] - (me["E_stored"] - e0)
    assert np.max(np.abs(balance)) < 1000 * RTOL * np.max(np.abs(me["W_input"]))


def test_lift_off_ends_model_exchange_with_the_co_simulation_message():
    """The default antibacklash preload loses contact at the first breakaway: fmi2Error in
    both interfaces, with the same message."""
    messages = {}
    for fmi_type in ("CoSimulation", "ModelExchange"):
        log = LogCapture()
        with pytest.raises(Exception):
            run(ANTIBACKLASH, fmi_type, {"omega_in": 2.0, "F_load": -50.0}, logger=log)
        errors = [m for s, _, m in log.records if s == 3]
        assert errors, log.text()
        messages[fmi_type] = errors[-1].split(": ", 1)[1]
    assert "N1" in messages["CoSimulation"]
    # the same text; the instant of the lift-off as the two integrators located it
    number = re.compile(r"-?\d+\.\d+(?:e-?\d+)?")
    assert number.sub("#", messages["ModelExchange"]) == number.sub("#", messages["CoSimulation"])
    t_me, t_cs = (float(number.findall(messages[k])[0]) for k in ("ModelExchange", "CoSimulation"))
    assert abs(t_me - t_cs) < 1e-9
