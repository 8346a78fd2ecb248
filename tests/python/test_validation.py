"""(a) fmpy's validator finds no problem in any of the seven packaged FMUs."""

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmuhelp import MODELS, SECTION, fmu_path, variables


@pytest.mark.parametrize("model", MODELS)
def test_validate_fmu_reports_no_problems(model):
    problems = validate_fmu(str(fmu_path(model)))
    assert problems == [], f"{model}: validate_fmu found:\n" + "\n".join(problems)


@pytest.mark.parametrize("model", MODELS)
def test_model_description_matches_the_table(model):
    """The packaged interface is the one of crates/models/models.toml (names and value references)."""
    md = read_model_description(str(fmu_path(model)))
    assert md.fmiVersion == "2.0"
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == model
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    packaged = {v.name: v.valueReference for v in md.modelVariables}
    table = {v["name"]: v["vr"] for v in variables(model)}
    assert packaged == table, f"{model} (section {SECTION[model]})"
