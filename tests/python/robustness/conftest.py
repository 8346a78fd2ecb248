"""Fixtures of the robustness tests: the packaged library loaded with ctypes, and the
packaged modelDescription.xml of every FMU read with fmpy (so that the variables come from what
a master sees, not from the Rust table)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fmi2ctypes  # noqa: E402


@pytest.fixture(scope="session")
def lib_path(tmp_path_factory):
    fmu = fmi2ctypes.FMU_DIR / "LeadScrewBasic.fmu"
    if not fmu.is_file():
        pytest.exit(f"{fmu} missing: build it with `cargo run --release -p packaging`", returncode=1)
    return fmi2ctypes.extract_library(tmp_path_factory.mktemp("lib"))


@pytest.fixture(scope="session")
def lib(lib_path):
    return fmi2ctypes.load(lib_path)


@pytest.fixture(scope="session")
def models():
    """[(identifier, guid, ModelDescription)] of the seven packaged FMUs."""
    from fmpy import read_model_description

    out = []
    for fmu in sorted(fmi2ctypes.FMU_DIR.glob("LeadScrew*.fmu")):
        md = read_model_description(str(fmu))
        out.append((md.coSimulation.modelIdentifier, md.guid, md))
    assert len(out) == 7, out
    return out
