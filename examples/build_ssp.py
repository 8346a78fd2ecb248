"""Builds the servo axis as an SSP 1.0 archive: examples/servo_axis.ssd as SystemStructure.ssd and
the three FMUs it names under resources/.

    venv/bin/python examples/build_ssp.py [DEST]     (default DEST: examples/servo_axis.ssp)

The FMUs come from fmus.ensure_fmus (the lead screw FMUs of the packaging step, the motor and
controller FMUs of build_fmus.py), so the archive always holds the FMUs of the current sources.
"""

import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from fmus import ensure_fmus  # noqa: E402

SSD = HERE / "servo_axis.ssd"
COMPONENTS = ("ServoController", "DCMotorElectrical", "LeadScrewBasic")


def build(dest=None, fmus=None):
    """Writes the archive to `dest` (default examples/servo_axis.ssp); returns its path."""
    dest = Path(dest or HERE / "servo_axis.ssp")
    paths = fmus or ensure_fmus(COMPONENTS)
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(SSD, "SystemStructure.ssd")
        for name in COMPONENTS:
            z.write(paths[name], f"resources/{name}.fmu")
    return dest


if __name__ == "__main__":
    print(f"wrote {build(sys.argv[1] if len(sys.argv) > 1 else None)}")
