"""Every FMU in a second master nobody here wrote, libcosim (through libcosimpy), against fmpy on
the same time grid: the results must be equal (the two masters call the same fmi2DoStep
sequence; only the rounding of their time sums differs: the same modes and event counts at
every communication point, the Reals to the integrator's tolerance), and the selectors `drive` and
`configuration`, which are Integers, must reach the FMU from libcosim (it ignores Enumeration
variables)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

from fmuhelp import BASIC, MODELS, fmu_path

STEP_NS = 10_000  # libcosim counts time in nanoseconds: 1e-5 s, the DefaultExperiment's step
STEPS = 2000  # 20 ms: some ten stick-slip cycles of the basic model
STEP = STEP_NS * 1e-9
STOP = STEPS * STEP
RTOL = 1e-8  # the FMU's default relative tolerance (neither master sets one)

log_output_level(CosimLogLevel.ERROR)


def libcosim_run(model: str, reals: dict | None = None, ints: dict | None = None):
    """Runs one instance of `model` in libcosim with fixed steps; returns (ok, {name: array})
    with every output at t = STEP, 2 STEP, ..., STOP."""
    ex = CosimExecution.from_step_size(step_size=STEP_NS)
    series = CosimObserver.create_time_series(buffer_size=STEPS + 10)
    ex.add_observer(series)
    slave = ex.add_local_slave(CosimLocalSlave(fmu_path=str(fmu_path(model)), instance_name="screw"))
    variables = {v.name.decode(): v for v in ex.slave_variables(slave)}
    for name, value in (reals or {}).items():
        assert ex.real_initial_value(slave, variables[name].reference, float(value)), name
    for name, value in (ints or {}).items():
        assert ex.integer_initial_value(slave, variables[name].reference, int(value)), name
    outputs = {
        n: CosimVariableType(v.type)
        for n, v in variables.items()
        if CosimVariableCausality(v.causality) == CosimVariableCausality.OUTPUT
        and CosimVariableType(v.type) in (CosimVariableType.REAL, CosimVariableType.INTEGER)
    }
    for n, t in outputs.items():
        series.start_time_series(slave, variables[n].reference, t)
    ok = ex.simulate_until(STEPS * STEP_NS)
    if not ok:
        return False, {}
    result = {}
    for name, t in outputs.items():
        get = series.time_series_real_samples if t == CosimVariableType.REAL else series.time_series_integer_samples
        # the samples after steps 1..STEPS (libcosimpy takes a step number 0 for an empty slot, so
        # the sample of step 0, at t = 0, is not read back reliably)
        times, steps, values = get(slave, variables[name].reference, from_step=1, sample_count=STEPS + 1)
        assert list(steps) == list(range(1, STEPS + 1)), (name, len(steps))
        assert all(t == k * STEP_NS for k, t in zip(steps, times)), name
        result[name] = np.asarray(values)
    return True, result


def fmpy_run(model: str, start_values: dict | None = None):
    return fmpy.simulate_fmu(
        str(fmu_path(model)), stop_time=STOP, output_interval=STEP, start_values=start_values or {}
    )


def assert_equal_results(model: str, cosim: dict, ref) -> None:
    assert len(ref) == STEPS + 1, model
    assert np.allclose(ref["time"], np.arange(STEPS + 1) * STEP, rtol=0, atol=1e-15)
    for name, values in cosim.items():
        theirs = np.asarray(ref[name])[1:]
        if values.dtype.kind in "iu":
            assert np.array_equal(values, theirs.astype(values.dtype)), f"{model}: {name} differs"
        else:
            # The two masters' communication points differ by the round-off of their time sums
            # (a few ulps of t), and the FMU's adaptive integrator then takes other steps: the
            # results agree to its relative tolerance, the default 1e-8 that both leave in force
            # (the rigid models to round-off, the compliant ones to about 1e-9).
            scale = max(np.max(np.abs(theirs)), 1e-300)
            dev = np.max(np.abs(values - theirs))
            assert dev <= RTOL * scale, f"{model}: {name} differs by {dev:.3e} (scale {scale:.3e})"


@pytest.mark.parametrize("model", MODELS)
def test_every_fmu_runs_in_libcosim_as_in_fmpy(model):
    """The DefaultExperiment's scenario (the start values: 2 rad/s against a 50 N load) on the
    DefaultExperiment's step, in both masters."""
    ok, cosim = libcosim_run(model)
    assert ok, f"{model}: libcosim's simulation failed"
    ref = fmpy_run(model)
    assert_equal_results(model, cosim, ref)
    # the scenario shows stick-slip in libcosim too
    assert (cosim["mode"] == 0).any() and (cosim["mode"] == 1).any(), model
    assert cosim["events"][-1] > 2, model


def test_drive_is_settable_in_libcosim():
    """drive = 1 (angle) in libcosim: theta_i = theta_in = 0, held (within a step it moves by
    its slope omega_in h = 2e-5 rad at most), so the coupling torque stays far below the
    breakaway torque and the screw does not turn; with the default drive = 2 (speed) it turns at
    2 rad/s. libcosim and fmpy agree on both."""
    ok, angle = libcosim_run(BASIC, ints={"drive": 1})
    assert ok
    assert_equal_results(BASIC, angle, fmpy_run(BASIC, {"drive": 1}))
    assert np.max(np.abs(angle["theta"])) < 1e-4
    assert angle["events"][-1] == 0
    ok, speed = libcosim_run(BASIC, ints={"drive": 2})
    assert ok
    assert speed["theta"][-1] > 0.5 * 2.0 * STOP


def test_configuration_is_settable_in_libcosim():
    """configuration: the four configurations of 5.3 give one trajectory for equal I and m
    (docs/physics.md §4.1), and a value outside min..max is refused at initialization, so the
    value reaches the FMU."""
    ok, standard = libcosim_run(BASIC, ints={"configuration": 1})
    assert ok
    ok, fixed_screw = libcosim_run(BASIC, ints={"configuration": 4})
    assert ok
    for name in standard:
        assert np.array_equal(standard[name], fixed_screw[name]), name
    # libcosim ends the process when an FMU's initialization fails: run it in a child process
    child = subprocess.run(
        [sys.executable, "-c", CHILD.format(model=BASIC)],
        cwd=Path(__file__).parent,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert child.returncode != 0 and "SIMULATED" not in child.stdout, child.stdout
    assert "parameter configuration = 5: must be 1 (standard)" in child.stdout + child.stderr


CHILD = """
from test_libcosim import libcosim_run
ok, _ = libcosim_run("{model}", ints={{"configuration": 5}})
print("SIMULATED" if ok else "REFUSED")
raise SystemExit(0 if ok else 1)
"""
