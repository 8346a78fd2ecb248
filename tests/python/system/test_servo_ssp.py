"""The servo axis' SSP archive (examples/servo_axis.ssp, built by examples/build_ssp.py from
servo_axis.ssd and the current FMUs) run by a second master, libcosim (libcosimpy), against the
fmpy loop of examples/servo_axis.py.

libcosim's fixed-step algorithm is a Jacobi master: it resolves the connections once at the
initialization, and afterwards every FMU steps from the inputs of the last communication point
and its outputs are transferred after the step, so the controller's direct feedthrough (voltage
from theta_m, omega_m) acts one step late; its communication points are integer nanoseconds,
converted to seconds for fmi2DoStep. The fmpy loop with master="jacobi", feedthrough=False and
ns_grid=True makes the same calls with the same arguments: the results must be equal. On the
fmpy loop's own grid (t_k = k h) the times differ in the last bits, and only the lead screw
FMU's adaptive integrator, which places its steps by its relative tolerance 1e-8, sees that.

libcosim ends the process when an FMU's initialization fails: it runs in a child process."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import build_ssp
import servo_axis as S

EXAMPLES = Path(build_ssp.__file__).resolve().parent
T_END = 0.6
H = 1e-3
RTOL = 1e-8  # the lead screw FMU's default relative tolerance (no master sets one)
K, J_M = 100.0, S.MOTOR["J"]  # the coupling and the rotor: the mode sqrt(k/J_m) = 1414 rad/s

CHILD = """
import json, sys
sys.path.insert(0, {examples!r})
import numpy as np
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
import build_ssp
log_output_level(CosimLogLevel.{level})
r = build_ssp.run_libcosim({ssp!r}, t_end={t_end!r})
np.savez({out!r}, **r)
print("SIMULATED", flush=True)
import os
os._exit(0)
"""


def run_child(ssp, out, t_end, level="ERROR"):
    code = CHILD.format(examples=str(EXAMPLES), ssp=str(ssp), out=str(out), t_end=t_end, level=level)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def ssp(fmus, tmp_path_factory):
    return build_ssp.build(tmp_path_factory.mktemp("ssp") / "servo_axis.ssp", fmus=fmus)


@pytest.fixture(scope="module")
def cosim(ssp, tmp_path_factory):
    out = tmp_path_factory.mktemp("libcosim") / "run.npz"
    child = run_child(ssp, out, T_END)
    assert child.returncode == 0 and "SIMULATED" in child.stdout, child.stdout + child.stderr
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


# libcosim's outputs and the fmpy loop's, by name
PAIRS = {
    "screw_theta_motor": "motor_theta",
    "screw_omega_motor": "motor_omega",
    "screw_tau_coupling": "tau_coupling",
    "screw_x": "x",
    "motor_current": "current",
    "controller_voltage": "voltage",
    "controller_theta_ref": "theta_ref",
}


def test_libcosim_calls_setup_experiment_before_initialization(ssp, tmp_path):
    """The order FMI 2.0 prescribes (fmi2SetupExperiment, then fmi2EnterInitializationMode), as
    the lead screw FMU's logCalls records it in libcosim's log; the archive's parameters reach
    the FMU (drive = 3 is an Integer, omega_in = 0 is the rotor's start)."""
    child = run_child(ssp, tmp_path / "short.npz", 0.002, level="TRACE")
    log = child.stdout + child.stderr
    assert child.returncode == 0 and "SIMULATED" in child.stdout, log[-3000:]
    screw = [line for line in log.splitlines() if "category=logCalls" in line]
    calls = [line.split("category=logCalls] ")[1].split("(")[0] for line in screw]
    first = {name: calls.index(name) for name in
             ("fmi2Instantiate", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
              "fmi2ExitInitializationMode", "fmi2DoStep")}
    assert list(first.values()) == sorted(first.values()), first
    assert any("fmi2SetInteger(nvr=1)" in line for line in screw)


def test_libcosim_runs_the_ssp_as_the_fmpy_loop_on_its_grid(cosim, fmus):
    """The fmpy loop in libcosim's order and on its time grid: equal results, bit for bit."""
    n = int(round(T_END / H))
    assert len(cosim["t"]) == n
    assert np.allclose(cosim["t"], np.arange(1, n + 1) * H, rtol=0, atol=1e-12)
    ref = S.simulate(S.SLOW, h=H, t_end=T_END, fmus=fmus, master="jacobi", feedthrough=False,
                     ns_grid=True)
    for theirs, ours in PAIRS.items():
        assert np.array_equal(cosim[theirs], ref[ours][1:]), theirs
    assert np.array_equal(cosim["mode"], ref["mode"][1:])
    # and it is the stick-slip of the example
    assert 0.2 < np.mean(cosim["mode"] == 0) < 0.99


def test_libcosim_against_the_fmpy_loop_on_its_own_grid(cosim, fmus):
    """The fmpy loop on t_k = k h: the two grids differ by a few ulps of t, and the lead screw's
    integrator then steps differently within its tolerance. Angles and positions agree to that
    relative tolerance of their range; speeds to it times the rotor's ringing sqrt(k/J_m) (a
    phase error of the 1414 rad/s oscillation); everything fed by the speed (the current through
    the back-EMF, the voltage through the speed gain) to that too; the modes are the same."""
    ref = S.simulate(S.SLOW, h=H, t_end=T_END, fmus=fmus, master="jacobi", feedthrough=False)
    n = len(cosim["t"])
    grid = np.array([(k + 1) * round(H * 1e9) / 1e9 for k in range(n)])
    assert 0 < np.max(np.abs(grid - ref["t"][1:])) < 1e-15 * T_END * 10
    theta_scale = np.max(np.abs(ref["motor_theta"]))
    d_theta = np.max(np.abs(cosim["screw_theta_motor"] - ref["motor_theta"][1:]))
    assert d_theta <= RTOL * theta_scale, d_theta
    bound_omega = np.sqrt(K / J_M) * RTOL * theta_scale
    d_omega = np.max(np.abs(cosim["screw_omega_motor"] - ref["motor_omega"][1:]))
    assert d_omega <= bound_omega, (d_omega, bound_omega)
    # the voltage through the controller's gains on the speed (Kd) and the angle (Kp); the
    # current follows the voltage less the back-EMF k_t omega, over R
    kp, kd = 20.0, 0.5
    bound_v = kd * bound_omega + kp * RTOL * theta_scale
    d_v = np.max(np.abs(cosim["controller_voltage"] - ref["voltage"][1:]))
    assert d_v <= bound_v, (d_v, bound_v)
    bound_i = (bound_v + S.MOTOR["k_t"] * bound_omega) / S.MOTOR["R"]
    d_i = np.max(np.abs(cosim["motor_current"] - ref["current"][1:]))
    assert d_i <= bound_i, (d_i, bound_i)
    print(f"theta {d_theta:.3e} <= {RTOL * theta_scale:.3e}, omega {d_omega:.3e} <= "
          f"{bound_omega:.3e}, voltage {d_v:.3e} <= {bound_v:.3e}, current {d_i:.3e} <= {bound_i:.3e}")
    assert np.array_equal(cosim["mode"], ref["mode"][1:])
