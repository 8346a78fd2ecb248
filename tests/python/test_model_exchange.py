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
    """A preload of 100 N (delta_n = 1e-3 m) loses contact at the first breakaway: fmi2Error in
    both interfaces, with the same message."""
    messages = {}
    for fmi_type in ("CoSimulation", "ModelExchange"):
        log = LogCapture()
        with pytest.raises(Exception):
            run(ANTIBACKLASH, fmi_type, {"omega_in": 2.0, "F_load": -50.0, "delta_n": 1e-3},
                logger=log)
        errors = [m for s, _, m in log.records if s == 3]
        assert errors, log.text()
        messages[fmi_type] = errors[-1].split(": ", 1)[1]
    assert "N1" in messages["CoSimulation"]
    # the same text; the instant of the lift-off as the two integrators located it
    number = re.compile(r"-?\d+\.\d+(?:e-?\d+)?")
    assert number.sub("#", messages["ModelExchange"]) == number.sub("#", messages["CoSimulation"])
    t_me, t_cs = (float(number.findall(messages[k])[0]) for k in ("ModelExchange", "CoSimulation"))
    assert abs(t_me - t_cs) < 1e-9


# ------------------------------------------------------------------ the state machine
# FMI 2.0.5 §3.2.3, the table of the functions a master may call in each state of a Model
# Exchange instance (written out here from the standard, not from src/fmi2/states.rs), for the
# Model Exchange functions and the shared ones whose rows differ from Co-Simulation's.
STATES = ["instantiated", "initializationMode", "eventMode", "continuousTimeMode", "terminated",
          "error"]
ALLOWED = {
    "setTime": {"eventMode", "continuousTimeMode"},
    "setContinuousStates": {"continuousTimeMode"},
    "enterEventMode": {"eventMode", "continuousTimeMode"},
    "newDiscreteStates": {"eventMode"},
    "enterContinuousTimeMode": {"eventMode"},
    "completedIntegratorStep": {"continuousTimeMode"},
    "getDerivatives": {"initializationMode", "eventMode", "continuousTimeMode", "terminated",
                       "error"},
    "getEventIndicators": {"initializationMode", "eventMode", "continuousTimeMode", "terminated",
                           "error"},
    "getContinuousStates": {"initializationMode", "eventMode", "continuousTimeMode",
                            "terminated", "error"},
    "getNominalsOfContinuousStates": {"instantiated", "eventMode", "continuousTimeMode",
                                      "terminated", "error"},
    "terminate": {"eventMode", "continuousTimeMode"},
    "setInteger": {"instantiated", "initializationMode", "eventMode"},
}


def me_instance(state: str):
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model

    md = fmpy.read_model_description(str(fmu_path("LeadScrewBasic")))
    d = extract(str(fmu_path("LeadScrewBasic")))
    log = LogCapture()
    m = FMU2Model(guid=md.guid, unzipDirectory=d, modelIdentifier="LeadScrewBasic",
                  instanceName="sm")
    m.instantiate(callbacks=log.callbacks)
    m.setupExperiment(startTime=0.0)
    if state != "instantiated":
        m.enterInitializationMode()
    if state not in ("instantiated", "initializationMode"):
        m.exitInitializationMode()
    if state == "continuousTimeMode":
        m.enterContinuousTimeMode()
    if state == "terminated":
        m.terminate()
    if state == "error":
        with pytest.raises(Exception):
            m.setReal([20], [float("nan")])  # theta_in = NaN: fmi2Error
    return md, m, log, d


def call(md, m, name):
    from ctypes import POINTER, c_double

    n = md.numberOfContinuousStates
    buf = np.zeros(max(n, md.numberOfEventIndicators))
    p = buf.ctypes.data_as(POINTER(c_double))
    vr_drive = next(v.valueReference for v in md.modelVariables if v.name == "drive")
    calls = {
        "setTime": lambda: m.setTime(0.0),
        "setContinuousStates": lambda: m.setContinuousStates(p, n),
        "enterEventMode": m.enterEventMode,
        "newDiscreteStates": m.newDiscreteStates,
        "enterContinuousTimeMode": m.enterContinuousTimeMode,
        "completedIntegratorStep": m.completedIntegratorStep,
        "getDerivatives": lambda: m.getDerivatives(p, n),
        "getEventIndicators": lambda: m.getEventIndicators(p, md.numberOfEventIndicators),
        "getContinuousStates": lambda: m.getContinuousStates(p, n),
        "getNominalsOfContinuousStates": lambda: m.getNominalsOfContinuousStates(p, n),
        "terminate": m.terminate,
        "setInteger": lambda: m.setInteger([vr_drive], [2]),
    }
    calls[name]()


@pytest.mark.parametrize("state", STATES)
def test_model_exchange_call_sequences_follow_the_standard(state):
    import shutil

    for name, allowed in ALLOWED.items():
        md, m, log, d = me_instance(state)
        try:
            if state in allowed and name == "setInteger" and state == "eventMode":
                # allowed by the table; drive is a fixed parameter, which the instance refuses
                # after initialization for that reason, not for the call sequence
                with pytest.raises(Exception):
                    call(md, m, name)
                assert not any("Illegal call sequence" in msg for _, _, msg in log.records)
                assert any("cannot be set now" in msg for _, _, msg in log.records), log.text()
            elif state in allowed:
                call(md, m, name)  # raises on fmi2Error
            else:
                with pytest.raises(Exception):
                    call(md, m, name)
                assert any("Illegal call sequence" in msg for _, _, msg in log.records), (
                    name, log.text())
        finally:
            m.freeInstance()
            shutil.rmtree(d, ignore_errors=True)

