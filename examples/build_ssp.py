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



def run_libcosim(ssp, t_end=0.6, step=1e-3):
    """Runs the archive with libcosim (libcosimpy) in fixed steps of `step` (the archive's
    FixedStepAlgorithm annotation says 1 ms); returns the controller's, motor's and screw's
    outputs after every step, as arrays by name (`t` the time of each sample: step, 2 step, ...).

    libcosim ends the process when an FMU's initialization fails: call this in a child process
    where that matters."""
    import numpy as np
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(step * 1e9)))
    if ex is None:
        raise RuntimeError(f"libcosim could not load {ssp}")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {
        name: {v.name.decode(): v.reference for v in ex.slave_variables(index[name])}
        for name in index
    }
    read = {
        "screw": ["theta_motor", "omega_motor", "tau_coupling", "x", "W_input"],
        "motor": ["current", "torque", "W_shaft"],
        "controller": ["voltage", "theta_ref"],
    }
    out = {f"{s}_{n}": [] for s, names in read.items() for n in names}
    out["t"] = []
    out["mode"] = []
    n = int(round(t_end / step))
    for k in range(1, n + 1):
        # one step at a time (CosimExecution.start would run on its own until stopped)
        if not ex.step():
            raise RuntimeError(f"libcosim: step {k} of {ssp} failed")
        for s, names in read.items():
            values = obs.last_real_values(index[s], [refs[s][nm] for nm in names])
            for nm, v in zip(names, values):
                out[f"{s}_{nm}"].append(v)
        out["mode"].append(obs.last_integer_values(index["screw"], [refs["screw"]["mode"]])[0])
        out["t"].append(ex.status().current_time * 1e-9)
    return {k: np.array(v) for k, v in out.items()}


if __name__ == "__main__":
    print(f"wrote {build(sys.argv[1] if len(sys.argv) > 1 else None)}")
