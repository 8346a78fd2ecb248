"""(h) drive = angle with theta_in and its first input derivative set at every communication
point reproduces the speed drive with omega_in = that slope."""

from __future__ import annotations

import numpy as np

from fmuhelp import BASIC, DEMO_INPUTS, Slave

ANGLE, SPEED = 1, 2  # the Drive enumeration of models.toml
H = 1e-4
N_STEPS = 300  # 0.03 s: several stick-slip cycles
NAMES = ["theta", "omega", "x", "v", "tau_coupling", "N", "W_input", "E_dissipated", "E_stored"]


def test_angle_drive_with_input_derivative_equals_speed_drive(unzipped):
    slope = DEMO_INPUTS["omega_in"]
    load = DEMO_INPUTS["F_load"]
    rows = {ANGLE: [], SPEED: []}
    modes = {ANGLE: [], SPEED: []}
    with Slave(unzipped[BASIC], "angle") as a, Slave(unzipped[BASIC], "speed") as s:
        # omega_in = 0 with the angle drive: without the derivative the screw would not move
        a.initialize(drive=ANGLE, omega_in=0.0, F_load=load, theta_in=0.0)
        s.initialize(drive=SPEED, omega_in=slope, F_load=load)
        vr_theta_in = a.vr("theta_in")
        for i in range(N_STEPS):
            t = i * H
            a.set(theta_in=slope * t)
            a.fmu.setRealInputDerivatives([vr_theta_in], [1], [slope])
            a.step(H)
            s.step(H)
            for inst, drv in ((a, ANGLE), (s, SPEED)):
                rows[drv].append(inst.get_reals(NAMES))
                modes[drv].append(inst.get_ints(["mode", "events"]))
    A, S = np.asarray(rows[ANGLE]), np.asarray(rows[SPEED])
    assert np.array_equal(np.asarray(modes[ANGLE]), np.asarray(modes[SPEED])), "modes/events differ"
    assert (np.asarray(modes[SPEED])[:, 0] == 0).any(), "the run must include stick phases"
    for j, name in enumerate(NAMES):
        scale = np.max(np.abs(S[:, j]))
        err = np.max(np.abs(A[:, j] - S[:, j])) / scale
        assert err < 1e-9, f"{name}: angle drive differs from speed drive by {err:.2e} of its max"
    assert np.max(np.abs(S[:, 0])) > 0.01, "the screw must turn"
