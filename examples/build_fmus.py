"""Builds the motor (whole, and its electrical side alone) and controller FMUs of the servo-axis
example with pythonfmu.

    venv/bin/python examples/build_fmus.py [DEST]      (default DEST: the folder of fmus.fmu_dir(),
                                                        target/fmu)

writes DEST/DCMotor.fmu, DEST/DCMotorElectrical.fmu and DEST/ServoController.fmu. pythonfmu packs the script and its own
Python sources into resources/ and its prebuilt FMI wrapper (shipped in the PyPI wheel) into
binaries/; nothing is downloaded. The FMUs run the Python of the process that loads them (fmpy in
the venv), which needs numpy.
"""

import sys
from pathlib import Path

from pythonfmu.builder import FmuBuilder

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SOURCES = [
    HERE / "motor" / "dc_motor.py",
    HERE / "motor" / "dc_motor_electrical.py",
    HERE / "controller" / "servo_controller.py",
]


def build(dest=None):
    """Builds the three FMUs into `dest` (default target/fmu); returns {model name: path}."""
    if dest is None:
        from fmus import fmu_dir

        dest = fmu_dir()
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for src in SOURCES:
        fmu = Path(FmuBuilder.build_FMU(src, dest=dest))
        out[fmu.stem] = fmu
    return out


if __name__ == "__main__":
    for name, path in build(sys.argv[1] if len(sys.argv) > 1 else None).items():
        print(f"wrote {path} ({name})")
