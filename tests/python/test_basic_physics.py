"""The basic model (book 5.3) through its packaged FMU, against expectations computed here from
the formulas of docs/physics.md and the defaults of crates/models/models.toml; never against
numbers the FMU produced itself."""

from __future__ import annotations

import math
import re

import fmpy
import numpy as np
import pytest

from fmuhelp import (
    BASIC,
    DEMO_INPUTS,
    ERROR,
    FMICallException,
    LogCapture,
    defaults,
    fmu_path,
    mu,
    xi,
)

P = defaults(BASIC)
R_M, LAM, I, M, K = P["r_m"], P["lead_angle"], P["I"], P["m"], P["k"]
TAN_L = math.tan(LAM)


def simulate(stop_time, output_interval, start_values, **kw):
    return fmpy.simulate_fmu(
        str(fmu_path(BASIC)),
        stop_time=stop_time,
        output_interval=output_interval,
        start_values=start_values,
        **kw,
    )


@pytest.fixture(scope="module")
def stick_slip():
    """The demonstration: speed drive at 2 rad/s against a 50 N resisting load, 0.05 s."""
    return simulate(0.05, 1e-5, DEMO_INPUTS)


def phases(stuck: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) sample indices of each run of True in `stuck`."""
    d = np.diff(np.concatenate([[0], stuck.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts, ends))


# ---------------------------------------------------------------------------- (b) check 1
def steady_sliding_expectation(p: dict, omega: float, R: float):
    """Closed-form check 1 (docs/physics.md §9) for forward sliding at constant input speed omega:
    k(theta_i - theta) = (c - r_m^2 tan(l) xi c_x) omega + r_m xi (R - F0 s) + T0 s, with xi at
    mu_s = mu(v_s) sgn(v_s N) and the sign of N that is consistent with the normal force of
    (5.14)/(5.15). Returns (tau, N, mu_s) of the one consistent hypothesis."""
    r_m, lam, inertia, m = p["r_m"], p["lead_angle"], p["I"], p["m"]
    c, T0, c_x, F0 = p["c"], p["T0"], p["c_x"], p["F0"]
    tl = math.tan(lam)
    s = math.copysign(1.0, omega)
    v_s = r_m * omega / math.cos(lam)
    consistent = []
    for sigma in (+1.0, -1.0):  # assumed sign of N
        mu_s = mu(v_s, p) * math.copysign(1.0, v_s * sigma)
        x = xi(mu_s, tl)
        tau = (c - r_m**2 * tl * x * c_x) * omega + r_m * x * (R - F0 * s) + T0 * s
        i_eff = inertia - r_m**2 * tl * x * m
        # N of docs/physics.md §4.1 with theta_dot = omega and k(theta - theta_i) = -tau
        N = (
            (R - F0 * s) * inertia
            - inertia * c_x * r_m * tl * omega
            + m * r_m * tl * (-tau + c * omega + T0 * s)
        ) / ((math.cos(lam) + mu_s * math.sin(lam)) * i_eff)
        if math.copysign(1.0, N) == sigma and i_eff > 0:
            consistent.append((tau, N, mu_s))
    assert len(consistent) == 1, f"expected one consistent flank, got {consistent}"
    return consistent[0]


def test_steady_sliding_matches_closed_form_check_1():
    omega, R = 50.0, -50.0
    p = dict(P, c=1e-3)  # more damping than the default, so that the start transient decays
    tau_exp, N_exp, _ = steady_sliding_expectation(p, omega, R)
    r = simulate(
        0.6,
        1e-3,
        {"omega_in": omega, "F_load": R, "c": p["c"]},
        relative_tolerance=1e-10,
    )
    tail = r["time"] >= 0.5  # the last 0.1 s: steady sliding
    assert np.all(r["mode"][tail] == 1), "the screw must slide forward in steady state"
    tau = r["tau_coupling"][tail]
    rel = np.max(np.abs(tau - tau_exp)) / abs(tau_exp)
    assert rel < 1e-6, f"tau_coupling {tau.min()!r}..{tau.max()!r}, expected {tau_exp!r} (rel {rel:.2e})"
    # the normal force of (5.14)/(5.15) on the consistent flank, and the sliding velocity
    N = r["N"][tail]
    assert np.max(np.abs(N - N_exp)) / abs(N_exp) < 1e-6, f"N {N[-1]!r}, expected {N_exp!r}"
    v_s = p["r_m"] * omega / math.cos(p["lead_angle"])
    assert np.max(np.abs(r["v_slip"][tail] - v_s)) / v_s < 1e-6


# ---------------------------------------------------------------------------- (c) stick-slip
def forward_breakaway_torque(p: dict, R: float) -> float:
    """r_m xi (R - F0) + T0 with xi at mu_s = -mu_coulomb: forward breakaway (s = +1) on the
    flank of a resisting load (N < 0, so sgn(v_s N) = -1), at zero sliding speed."""
    x = xi(-p["mu_coulomb"], math.tan(p["lead_angle"]))
    return p["r_m"] * x * (R - p["F0"]) + p["T0"]


def test_stick_slip_has_stick_phases_below_breakaway(stick_slip):
    r = stick_slip
    mode, omega, tau, theta = r["mode"], r["omega"], r["tau_coupling"], r["theta"]
    stuck = mode == 0
    assert stuck.any(), "no stick phase in the stick-slip scenario"
    assert (mode == 1).any(), "no forward slip in the stick-slip scenario"
    assert np.all(omega[stuck] == 0.0), "omega must be exactly 0 while stuck"
    ps = phases(stuck)
    assert len(ps) >= 3, f"expected repeated stick-slip, got {len(ps)} stick phases"

    tau_b = forward_breakaway_torque(P, DEMO_INPUTS["F_load"])
    assert tau_b > 0
    assert np.max(tau[stuck]) <= tau_b * (1 + 1e-9), (
        f"stuck with tau_coupling {np.max(tau[stuck])!r} above the breakaway torque {tau_b!r}"
    )
    # while stuck theta is held and tau = k (theta_i - theta) rises at k omega_in; each stick
    # phase that ends (in slip) ends at the breakaway torque, within one sample's rise.
    dt = r["time"][1] - r["time"][0]
    rise = K * DEMO_INPUTS["omega_in"] * dt
    for a, b in ps:
        th = theta[a : b + 1]
        assert np.ptp(th) <= 1e-12 * max(1.0, abs(th[0])), "theta moved while stuck"
        if b + 1 < len(mode):
            assert mode[b + 1] == 1, "a stick phase must end in forward slip"
            assert tau_b - rise * 1.001 <= tau[b] <= tau_b * (1 + 1e-9), (
                f"stick phase ending at t = {r['time'][b]:.6f} s: tau {tau[b]!r}, "
                f"breakaway torque {tau_b!r}"
            )


def test_kinematic_pair_holds(stick_slip):
    """Rigid threads: x = r_m tan(l) theta, v = r_m tan(l) omega, v_s = r_m omega / cos(l)."""
    r = stick_slip
    xs = np.max(np.abs(r["x"]))
    assert np.max(np.abs(r["x"] - R_M * TAN_L * r["theta"])) <= 1e-12 * xs
    vs = np.max(np.abs(r["v"]))
    assert np.max(np.abs(r["v"] - R_M * TAN_L * r["omega"])) <= 1e-12 * vs
    ss = np.max(np.abs(r["v_slip"]))
    assert np.max(np.abs(r["v_slip"] - R_M * r["omega"] / math.cos(LAM))) <= 1e-12 * ss


# ---------------------------------------------------------------------------- (e) tolerance
def test_tolerance_1e8_agrees_with_1e12():
    a = simulate(0.02, 1e-5, DEMO_INPUTS, relative_tolerance=1e-8)
    b = simulate(0.02, 1e-5, DEMO_INPUTS, relative_tolerance=1e-12)
    assert np.array_equal(a["time"], b["time"])
    assert (b["mode"] == 0).any() and (b["mode"] == 1).any(), "the scenario must stick and slip"
    for name in ("theta", "omega", "tau_coupling", "x", "W_input"):
        scale = np.max(np.abs(b[name]))
        err = np.max(np.abs(a[name] - b[name])) / scale
        assert err < 1e-6, f"{name}: tolerance 1e-8 differs from 1e-12 by {err:.2e} of its max"


# ---------------------------------------------------------------------------- (f) Painlevé
def test_painleve_is_reported():
    """m = 20 kg, assisting load F_load = +100 N, forward drive. At rest the drive is self-locked
    (mu(0) > tan(lambda)) and stays stuck until the coupling torque k*omega_in*t reaches the
    forward breakaway torque r_m xi(+mu_coulomb)(R - F0) + T0 of the flank N > 0, whose effective
    inertia I - r_m^2 tan(l) xi m is negative there: no slip on that flank is consistent. The FMU
    must report the kinematic constraint instability after that instant, at a state where the
    effective inertia it names is <= 0 (or vanishing, as the normal force grows without bound)."""
    stop = 0.05
    log = LogCapture()
    with pytest.raises(FMICallException) as info:
        simulate(stop, 1e-4, {"m": 20.0, "F_load": 100.0, "omega_in": 5.0}, logger=log)
    assert info.value.status == ERROR, str(info.value)
    msgs = [m for m in log.errors() if "kinematic constraint instability" in m]
    assert msgs, "no 'kinematic constraint instability' in the log:\n" + log.text()
    msg = msgs[0]
    assert "effective inertia" in msg, msg
    t = re.search(r"\bt\s*=\s*([-+0-9.eE]+)\s*s\b", msg)
    assert t, f"the time is not in the message: {msg}"
    x = xi(+P["mu_coulomb"], TAN_L)
    assert I - R_M**2 * TAN_L * x * 20.0 < 0, "the scenario must be in the Painleve regime"
    breakaway = R_M * x * (100.0 - P["F0"]) + P["T0"]
    t_breakaway = breakaway / (P["k"] * 5.0)
    assert t_breakaway < float(t.group(1)) <= stop, f"{msg} (breakaway at {t_breakaway} s)"
    value = re.search(r"effective inertia[^=]*=\s*([-+0-9.eE]+)", msg)
    assert value, f"the value of the effective inertia is not in the message: {msg}"
    got = float(value.group(1))
    assert got <= 1e-3 * I, f"effective inertia {got!r} reported, not <= 0 or vanishing"


# ---------------------------------------------------------------------------- (i) energy
def test_energy_balance_and_stored_energy(stick_slip):
    r = stick_slip
    t = r["time"]
    W, E, D = r["W_input"], r["E_stored"], r["E_dissipated"]
    balance = (E[-1] - E[0]) + D[-1]
    assert W[-1] > 0
    assert abs(W[-1] - balance) <= 1e-6 * abs(W[-1]), f"W_input {W[-1]!r}, dE + E_dissipated {balance!r}"
    # the balance along the whole run, relative to the final input work
    assert np.max(np.abs(W - (E - E[0]) - D)) <= 1e-6 * abs(W[-1])
    assert np.all(np.diff(D) >= -1e-15 * abs(D[-1])), "E_dissipated must not decrease"
    # E_stored from the outputs: 1/2 I omega^2 + 1/2 m v^2 + 1/2 k (theta_i - theta)^2,
    # theta_i = theta_in(0) + omega_in t with the speed drive
    theta_i = P["theta_in"] + DEMO_INPUTS["omega_in"] * t
    e = 0.5 * I * r["omega"] ** 2 + 0.5 * M * r["v"] ** 2 + 0.5 * K * (theta_i - r["theta"]) ** 2
    assert np.max(np.abs(e - E)) <= 1e-9 * np.max(np.abs(E))
    # tau_coupling = k (theta_i - theta)
    assert np.max(np.abs(r["tau_coupling"] - K * (theta_i - r["theta"]))) <= 1e-9 * np.max(
        np.abs(r["tau_coupling"])
    )
    # W_input = int tau omega_in dt + int F_load v dt = omega_in int tau dt + F_load (x - x0),
    # here by the trapezoidal rule on the output grid (hence the looser tolerance)
    w = DEMO_INPUTS["omega_in"] * np.trapezoid(r["tau_coupling"], t) + DEMO_INPUTS["F_load"] * (
        r["x"][-1] - r["x"][0]
    )
    assert abs(w - W[-1]) <= 1e-5 * abs(W[-1]), f"W_input {W[-1]!r}, integral of the input power {w!r}"
