"""(g) Invalid parameters of the basic model are rejected, each with its name in the log:
non-finite values already by fmi2SetReal, out-of-range values at fmi2ExitInitializationMode."""

from __future__ import annotations

import math
import re

import pytest

from fmuhelp import BASIC, ERROR, FMICallException, Slave, variables

REAL_PARAMETERS = [
    v["name"] for v in variables(BASIC) if v["causality"] == "parameter" and v["type"] == "Real"
]
REAL_INPUTS = [v["name"] for v in variables(BASIC) if v["causality"] == "input" and v["type"] == "Real"]


def names(name: str, text: str) -> bool:
    """The log names the variable: `name` as a whole word followed by `=` (its value)."""
    return re.search(rf"(?<![\w.]){re.escape(name)}\s*=", text) is not None


def test_parameter_list_is_complete():
    assert set(REAL_PARAMETERS) == {
        "r_m", "lead", "flank_angle", "I", "m", "k", "c", "T0", "c_x", "F0",
        "mu_coulomb", "mu_stribeck", "mu_viscous", "v_stribeck", "J_motor", "c_motor",
        "x_min", "x_max", "k_stop", "c_stop",
    }


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize("name", REAL_PARAMETERS + REAL_INPUTS)
def test_non_finite_value_is_rejected_by_set_real(unzipped, name, value):
    with Slave(unzipped[BASIC]) as s:
        s.fmu.setupExperiment()
        with pytest.raises(FMICallException) as info:
            s.set(**{name: value})
        assert info.value.status == ERROR, str(info.value)
        errors = s.log.errors()
        assert errors and names(name, errors[-1]), f"{name} = {value}:\n{s.log.text()}"
        # fmi2Error puts the instance in the error state; fmi2Reset brings back the defaults
        s.fmu.reset()
        s.initialize()


INVALID = [
    ("r_m", 0.0), ("r_m", -0.005),
    ("I", 0.0), ("I", -2e-6),
    ("m", 0.0), ("m", -5.0),
    ("lead", 0.0), ("lead", 1e-310),
    ("flank_angle", -0.1), ("flank_angle", math.pi / 2), ("flank_angle", 2.0),
    ("k", -1.0), ("c", -1e-4), ("T0", -0.005), ("c_x", -10.0), ("F0", -2.0),
    ("mu_coulomb", -0.2), ("mu_stribeck", -0.08), ("mu_viscous", -0.002),
    ("v_stribeck", 0.0), ("v_stribeck", -0.005),
    ("mu_stribeck", 0.3),  # > mu_coulomb = 0.2: negative friction coefficient at speed
    ("J_motor", 0.0), ("J_motor", -5e-5), ("c_motor", -1e-3),  # the rotor (docs/physics.md §3.9)
]


@pytest.mark.parametrize("name, value", INVALID, ids=[f"{n}={v:g}" for n, v in INVALID])
def test_invalid_parameter_is_rejected_at_exit_initialization(unzipped, name, value):
    with Slave(unzipped[BASIC]) as s:
        s.fmu.setupExperiment()
        s.set(**{name: value})  # finite: accepted here, validated at exitInitializationMode
        s.fmu.enterInitializationMode()
        with pytest.raises(FMICallException) as info:
            s.fmu.exitInitializationMode()
        assert info.value.status == ERROR, str(info.value)
        errors = s.log.errors()
        assert errors, f"{name} = {value}: no error in the log"
        assert names(name, "\n".join(errors)), f"{name} = {value}: not named in\n{s.log.text()}"


def test_valid_edge_values_are_accepted(unzipped):
    """Zero is allowed where the physics allows it (docs/physics.md §1.1) (no damping, no Coulomb friction)."""
    with Slave(unzipped[BASIC]) as s:
        s.initialize(k=0.0, c=0.0, T0=0.0, c_x=0.0, F0=0.0, mu_stribeck=0.0, mu_viscous=0.0,
                     mu_coulomb=0.0, c_motor=0.0)
        s.step(1e-3)
