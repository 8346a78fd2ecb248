"""The servo axis as an SSP 1.0 archive (examples/servo_axis.ssd with its three FMUs), run by the
Open Simulation Platform's master libcosim (libcosimpy), against the fmpy loop of servo_axis.py.

libcosim's fixed-step algorithm is a Jacobi exchange like the loop's, but it transfers the
controller's voltage after the step (the loop reads it at the communication point, after setting
the controller's inputs: direct feedthrough), so the two masters differ by one step of delay in
the control path: a first-order difference of their time grids. The test bounds it by the loop's
own change from h to h/2 (its first-order error), with a factor for the one delay."""

import numpy as np
import pytest

import servo_axis as S


@pytest.fixture(scope="module")
def cosim(fmus, tmp_path_factory):
    from build_ssp import build, run_libcosim

    import fmpy

    drive = [v for v in fmpy.read_model_description(str(fmus["LeadScrewBasic"])).modelVariables
             if v.name == "drive"][0]
    if drive.type == "Enumeration":
        pytest.skip("libcosim does not set Enumeration variables, and drive is one in this FMU: "
                    "the archive's drive = 3 (torque) would not reach the lead screw FMU")
    ssp = build(tmp_path_factory.mktemp("ssp") / "servo_axis.ssp", fmus)
    return run_libcosim(ssp, t_end=S.T_END)


def test_libcosim_loads_the_archive_and_runs_the_torque_drive(cosim):
    # the lead screw is in torque drive: its rotor turns with the motor torque it is given
    assert np.max(np.abs(cosim["motor_torque"])) > 0.1
    assert cosim["screw_omega_motor"][-1] == pytest.approx(1.0, abs=0.5)


def test_libcosim_matches_the_fmpy_loop_within_their_time_grids(fmus, cosim):
    loop = S.simulate(S.SLOW, h=1e-3, fmus=fmus, arrangement="torque")
    half = S.simulate(S.SLOW, h=5e-4, fmus=fmus, arrangement="torque")
    n = len(loop["t"])
    assert np.allclose(cosim["t"][:n], loop["t"])
    for name, key in (("x", "screw_x"), ("motor_theta", "screw_theta_motor")):
        grid = np.max(np.abs(loop[name] - half[name][::2]))
        diff = np.max(np.abs(cosim[key][:n] - loop[name]))
        assert diff <= 4.0 * grid, (name, diff, grid)
    # the energy through the motor port: the same to the first-order exchange error
    e_loop, p_loop, _, w_loop = S.power_check(loop)
    w_cosim = cosim["screw_W_input"][-1] - S.F_LOAD * (cosim["screw_x"][-1] - cosim["screw_x"][0])
    assert w_cosim == pytest.approx(w_loop, rel=0.05)
