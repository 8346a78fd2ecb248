"""Small helpers shared by the examples: where the FMUs are, and one FMU instance driven by name.

The lead screw FMUs come from `cargo run --release -p packaging` (target/fmu/LeadScrew*.fmu), the
motor and controller from `examples/build_fmus.py` (target/fmu/DCMotor.fmu, ServoController.fmu).
`LEADSCREW_FMU_DIR` overrides the folder; `CARGO_TARGET_DIR` moves it as it moves the packaging's.
"""

import os
import shutil
import subprocess
from pathlib import Path

import fmpy
from fmpy.fmi2 import FMU2Slave

ROOT = Path(__file__).resolve().parent.parent


def fmu_dir():
    """$LEADSCREW_FMU_DIR, else the packaging step's folder: $CARGO_TARGET_DIR/fmu or target/fmu."""
    if os.environ.get("LEADSCREW_FMU_DIR"):
        return Path(os.environ["LEADSCREW_FMU_DIR"])
    target = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target")
    return (target if target.is_absolute() else ROOT / target) / "fmu"


def ensure_fmus(names=("LeadScrewBasic", "DCMotor", "ServoController")):
    """Builds whatever of the named FMUs is missing (cargo packaging, pythonfmu); returns paths."""
    d = fmu_dir()
    paths = {n: d / f"{n}.fmu" for n in names}
    if any(not p.exists() for n, p in paths.items() if n.startswith("LeadScrew")):
        cargo = shutil.which("cargo")
        if cargo is None:
            raise RuntimeError(f"{d}: lead screw FMUs missing and no cargo to build them")
        subprocess.run([cargo, "run", "--release", "-q", "-p", "packaging"], cwd=ROOT, check=True)
    if any(not p.exists() for n, p in paths.items() if not n.startswith("LeadScrew")):
        from build_fmus import build

        build(d)
    return paths


class Unpacked:
    """An FMU extracted once (its model description and folder), to make many instances from."""

    def __init__(self, path, unzipdir=None):
        self.path = str(path)
        self.md = fmpy.read_model_description(self.path)
        self.unzipdir = unzipdir or fmpy.extract(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}

    def parameters(self, overrides=None):
        """The start values of the FMU's parameters as floats by name, with `overrides`."""
        # Reals, and the two enumerations the examples set themselves; integer parameters
        # such as the work limit max_steps keep their start values
        p = {v.name: float(v.start) for v in self.md.modelVariables
             if v.causality == "parameter" and v.start is not None
             and (v.type == "Real" or v.name in ("drive", "configuration"))}
        p.update({k: float(v) for k, v in (overrides or {}).items()})
        return p

    def instance(self, name="instance", **kw):
        return Instance(self, name, **kw)

    def cleanup(self):
        shutil.rmtree(self.unzipdir, ignore_errors=True)


class Instance:
    """One FMU2Slave, its variables set and read by name; `setup` runs the initialization."""

    def __init__(self, unpacked, name, start_values=None, tolerance=None, start_time=0.0):
        self.u = unpacked
        self.slave = FMU2Slave(
            guid=unpacked.md.guid,
            unzipDirectory=unpacked.unzipdir,
            modelIdentifier=unpacked.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.instantiate()
        self.slave.setupExperiment(tolerance=tolerance, startTime=start_time)
        self.set(start_values or {})
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def set(self, values):
        reals = [(self.u.vr[n], v) for n, v in values.items() if self.u.types[n] == "Real"]
        ints = [
            (self.u.vr[n], int(v))
            for n, v in values.items()
            if self.u.types[n] in ("Integer", "Enumeration")
        ]
        if reals:
            self.slave.setReal([r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.slave.setInteger([r for r, _ in ints], [v for _, v in ints])

    def refs(self, names):
        return [self.u.vr[n] for n in names]

    def get(self, names):
        return self.slave.getReal(self.refs(names))

    def get_int(self, names):
        return self.slave.getInteger(self.refs(names))

    def free(self):
        self.slave.terminate()
        self.slave.freeInstance()
