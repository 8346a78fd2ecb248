"""The seven models, lightly (their physics is tested on the Rust side): each runs the
stick-slip demonstration without error and keeps its energy balance
W_input = (E_stored - E_stored(0)) + E_dissipated."""

from __future__ import annotations

import fmpy
import numpy as np
import pytest

from fmuhelp import ANTIBACKLASH, ERROR, FMICallException, LogCapture, MODELS, defaults, demo_start_values, fmu_path

STOP = 0.05


@pytest.fixture(scope="module")
def demo_results():
    return {}


def demo(model, cache):
    if model not in cache:
        log = LogCapture()
        r = fmpy.simulate_fmu(
            str(fmu_path(model)),
            stop_time=STOP,
            output_interval=1e-5,
            start_values=demo_start_values(model),
            logger=log,
        )
        cache[model] = (r, log)
    return cache[model]


@pytest.mark.parametrize("model", MODELS)
def test_demo_scenario_runs(model, demo_results):
    r, log = demo(model, demo_results)
    assert not log.errors(), log.text()
    assert r["time"][-1] == pytest.approx(STOP, abs=1e-12)
    names = [n for n in r.dtype.names if n != "time"]
    for n in names:
        assert np.all(np.isfinite(r[n].astype(float))), f"{model}: {n} is not finite"
    assert r["theta"][-1] > 0 and r["x"][-1] > 0, f"{model}: the drive must advance"
    assert r["events"][-1] > 0, f"{model}: the stick-slip scenario must have events"
    # stick-slip: the thread friction group sticks and slips forward
    assert (r["mode"] == 0).any() and (r["mode"] == 1).any(), f"{model}: no stick-slip"


@pytest.mark.parametrize("model", MODELS)
def test_energy_balance(model, demo_results):
    r, _ = demo(model, demo_results)
    W, E, D = r["W_input"], r["E_stored"], r["E_dissipated"]
    balance = (E[-1] - E[0]) + D[-1]
    assert W[-1] > 0
    assert abs(W[-1] - balance) <= 1e-6 * abs(W[-1]), (
        f"{model}: W_input {W[-1]!r}, dE_stored + E_dissipated {balance!r}, "
        f"rel {abs(W[-1] - balance) / abs(W[-1]):.2e}"
    )
    assert np.all(D >= -1e-15) and np.all(np.diff(D) >= -1e-12 * D[-1]), f"{model}: E_dissipated decreases"


def test_antibacklash_small_preload_loses_contact():
    """With a preload P = k_n delta_n = 100 N (delta_n = 1e-3 m) the main nut half lifts off at the
    first breakaway of the demonstration; the FMU must report it, not simulate through it, and
    say which parameters raise the preload."""
    log = LogCapture()
    sv = {**demo_start_values(ANTIBACKLASH), "delta_n": 1e-3}
    with pytest.raises(FMICallException) as info:
        fmpy.simulate_fmu(str(fmu_path(ANTIBACKLASH)), stop_time=STOP, output_interval=1e-5,
                          start_values=sv, logger=log)
    assert info.value.status == ERROR
    lost = [m for m in log.errors() if "antibacklash contact lost" in m]
    assert lost, log.text()
    assert "delta_n" in lost[0] and "k_n" in lost[0], lost[0]


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_simulate_with_the_defaults_shows_stick_slip(model):
    """`fmpy simulate X.fmu` as a new user runs it: no start values, no stop time, the
    DefaultExperiment's; the result is the model's stick-slip, not rows of zeros."""
    md = fmpy.read_model_description(str(fmu_path(model)))
    de = md.defaultExperiment
    r = fmpy.simulate_fmu(str(fmu_path(model)))
    assert r["time"][-1] == pytest.approx(float(de.stopTime), abs=1e-12)
    # fmpy picks its output interval (a multiple of stepSize, about 500 points): 80 µs here,
    # some 19 points per stick-slip cycle
    assert len(r) > 500
    mode = r["mode"]
    assert (mode == 0).sum() > 20 and (mode == 1).sum() > 20, f"{model}: no stick-slip"
    assert r["events"][-1] >= 10
    # speed drive: the motor side of the coupling turned by 2 rad/s x stopTime, theta_i =
    # theta + tau_coupling / k, and the screw followed it
    k = defaults(model)["k"]
    theta_i = r["theta"][-1] + r["tau_coupling"][-1] / k
    assert theta_i == pytest.approx(2.0 * float(de.stopTime), rel=1e-9)
    assert r["theta"][-1] > 0.5 * theta_i
