"""What the README's two commands install: `bash packaging/demo` installs
packaging/requirements.txt only, which must hold exactly the demonstration's third-party
imports plus the build tools of the packaging (zig and cargo-zigbuild), and `bash tests/run`
installs that and tests/python/requirements.txt, which must hold every third-party import of the
test suite."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD_TOOLS = {"ziglang", "cargo-zigbuild"}
# the import name of a distribution where the two differ
IMPORT_NAME = {"ziglang": "ziglang", "cargo-zigbuild": None, "libcosimpy": "libcosimpy"}


def requirements(path: Path) -> set[str]:
    names = set()
    for line in path.read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            names.add(line.split("==", 1)[0].strip().lower())
    return names


def third_party_imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split(".")[0])
    return {n for n in found if n not in sys.stdlib_module_names}


def test_the_demo_installs_what_it_imports_and_nothing_else():
    demo = third_party_imports(ROOT / "packaging" / "demo.py")
    reqs = requirements(ROOT / "packaging" / "requirements.txt")
    assert demo == reqs - BUILD_TOOLS, (demo, reqs)
    assert BUILD_TOOLS <= reqs
    for unneeded in ("dask", "distributed", "pythonfmu", "pytest"):
        assert unneeded not in reqs


def test_the_suite_installs_what_it_imports():
    # the suite's own modules, and those of examples/ that tests/python/system imports
    local = {p.stem for d in ("tests/python", "examples") for p in (ROOT / d).rglob("*.py")}
    imports = set()
    for p in (ROOT / "tests" / "python").rglob("*.py"):
        imports |= third_party_imports(p)
    imports -= local
    installed = requirements(ROOT / "packaging" / "requirements.txt") | requirements(
        ROOT / "tests" / "python" / "requirements.txt"
    )
    missing = {i for i in imports if i not in installed and IMPORT_NAME.get(i, i) not in installed}
    assert not missing, missing


def test_tests_run_installs_libclang_and_both_requirement_files():
    run = (ROOT / "tests" / "run").read_text()
    assert "ENSURE_LIBCLANG=1" in run.split("source tests/ensure-system")[0]
    assert 'REQUIREMENTS="packaging/requirements.txt tests/python/requirements.txt"' in run
    demo = (ROOT / "packaging" / "demo").read_text()
    assert "REQUIREMENTS=" not in demo  # the default: packaging/requirements.txt
