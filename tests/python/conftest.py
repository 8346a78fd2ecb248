"""Session set-up of the pytest suite: the seven packaged FMUs must exist in target/fmu
(`bash tests/run` builds them first with `cargo run --release -p packaging`)."""

from __future__ import annotations

import zipfile

import pytest

from fmuhelp import FMU_DIR, MODELS, fmu_path


@pytest.fixture(scope="session", autouse=True)
def packaged_fmus():
    """{identifier: path} of the packaged FMUs. If any is missing, the session stops at the first
    test with one message that says which and how to build them (exit status 1)."""
    missing = [str(fmu_path(m)) for m in MODELS if not fmu_path(m).is_file()]
    if missing:
        pytest.exit(
            "packaged FMUs missing (build them with `cargo run --release -p packaging`, "
            "or run `bash tests/run`, which builds first): " + ", ".join(missing),
            returncode=1,
        )
    return {m: fmu_path(m) for m in MODELS}


@pytest.fixture(scope="session")
def unzipped(packaged_fmus, tmp_path_factory):
    """{identifier: directory} with each packaged FMU extracted once per session (for FMU2Slave)."""
    root = tmp_path_factory.mktemp("fmus")
    dirs = {}
    for m, path in packaged_fmus.items():
        d = root / m
        with zipfile.ZipFile(path) as z:
            z.extractall(d)
        dirs[m] = d
    return dirs


@pytest.fixture(scope="session")
def fmu_dir():
    return FMU_DIR
