"""System-level tests: the servo axis (pythonfmu motor and controller + the basic lead screw FMU)
and the stability map on Dask. Required packages: examples/requirements.txt (pythonfmu, dask,
distributed, fmpy, numpy, matplotlib, pytest); the lead screw FMU comes from
`cargo run --release -p packaging` (built here if missing)."""

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT / "examples"))


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """Paths of LeadScrewBasic (target/fmu, packaged if missing) and of DCMotor and
    ServoController, built by pythonfmu into a fresh folder (so the build itself is tested)."""
    from build_fmus import build
    from fmus import ensure_fmus

    paths = ensure_fmus(("LeadScrewBasic",))
    paths.update(build(tmp_path_factory.mktemp("pythonfmu")))
    return paths
