"""What engineers specify beyond the book (docs/physics.md §11), through the packaged FMUs: the
calculated parameters (lead angle, efficiencies, self-locking) against their closed forms, the
left hand as the mirrored right hand with end stops, a nut held by its end stop, and the errors
for bad lead, thread-form and end-stop parameters."""

from __future__ import annotations

import math

import pytest

from fmuhelp import ANTIBACKLASH, BASIC, ERROR, MODELS, FMICallException, Slave, lead_angle


def start(identifier: str) -> dict:
    return {"delta_n": 1e-2} if identifier == ANTIBACKLASH else {}


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize(
    "lead, alpha, mu1, mu2",
    [(0.002, 0.0, 0.2, 0.08), (-0.005, 0.2618, 0.2, 0.08), (0.01, 0.0, 0.03, 0.01)],
)
def test_calculated_parameters(unzipped, model, lead, alpha, mu1, mu2):
    """lead_angle = atan(|l| / (2 pi r_m)); efficiency_forward, efficiency_backward at
    mu' = (mu1 - mu2) / cos(alpha_n), tan(alpha_n) = tan(alpha) cos(lambda); self_locking when
    mu1 / cos(alpha_n) >= tan(lambda) (docs/physics.md §11.1-§11.3)."""
    with Slave(unzipped[model]) as s:
        s.initialize(lead=lead, flank_angle=alpha, mu_coulomb=mu1, mu_stribeck=mu2, **start(model))
        lam = lead_angle(lead, 0.005)
        tl = math.tan(lam)
        f = math.sqrt(1.0 + (math.tan(alpha) * math.cos(lam)) ** 2)
        mu = (mu1 - mu2) * f
        got = dict(zip(["lead_angle", "efficiency_forward", "efficiency_backward"],
                       s.get_reals(["lead_angle", "efficiency_forward", "efficiency_backward"])))
        assert got["lead_angle"] == pytest.approx(lam, rel=1e-14)
        assert got["efficiency_forward"] == pytest.approx(tl * (1 - mu * tl) / (tl + mu), rel=1e-12)
        assert got["efficiency_backward"] == pytest.approx((tl - mu) / (tl * (1 + mu * tl)), rel=1e-12)
        locking = s.fmu.getBoolean([s.vr("self_locking")])[0]
        assert bool(locking) == (mu1 * f >= tl)


OUT = ["theta", "omega", "x", "v", "N", "tau_coupling", "E_dissipated", "F_stop"]
AXIAL = {"x", "v", "F_stop"}


def run(unzipped, model, lead, load, x_min, x_max, n=200):
    rows = []
    with Slave(unzipped[model]) as s:
        s.initialize(tolerance=1e-9, lead=lead, F_load=load, omega_in=2.0, end_stops=True,
                     x_min=x_min, x_max=x_max, k_stop=1e6, c_stop=1e3, **start(model))
        for _ in range(n):
            s.step(1e-3)
            rows.append(s.get_reals(OUT))
    return rows


@pytest.mark.parametrize("model", [BASIC, "LeadScrewBacklash", "LeadScrewNutCompliance"])
def test_left_hand_with_stops_is_the_mirrored_right_hand(unzipped, model):
    """A left-hand run with F_load and the stop limits negated is the right-hand run with x, v and
    F_stop negated and everything else equal (docs/physics.md §11.1)."""
    right = run(unzipped, model, 0.002, -30.0, -2e-4, 5e-5)
    left = run(unzipped, model, -0.002, 30.0, -5e-5, 2e-4)
    assert any(row[OUT.index("F_stop")] != 0.0 for row in right), "the run must reach the stop"
    for a, b in zip(right, left):
        for name, x, y in zip(OUT, a, b):
            assert x == (-y if name in AXIAL else y), name


def test_nut_held_by_its_stop(unzipped):
    """Driven into its upper stop, the basic drive stays beyond x_max with the stop pushing back
    (F_stop < 0), the nut speed is zero while the threads stick, and the stop force balances the
    drive: with the threads self-locking the coupling torque stays below the breakaway torque with
    the stop force added to the load (check 1 at rest, docs/physics.md §11.5)."""
    with Slave(unzipped[BASIC]) as s:
        s.initialize(tolerance=1e-10, omega_in=1.0, F_load=0.0, end_stops=True, x_min=-1.0,
                     x_max=2e-4, k_stop=1e6, c_stop=1e3)
        r_m, tl, mu1, f0, t0 = 0.005, 0.002 / (2 * math.pi * 0.005), 0.2, 2.0, 0.005
        xi = (-mu1 - tl) / (1 - mu1 * tl)
        stuck = 0
        for _ in range(1500):  # the stop is reached at t = x_max / (r_m tan(lambda) omega_in) = 0.63 s
            s.step(1e-3)
            x, v, tau, fs = s.get_reals(["x", "v", "tau_coupling", "F_stop"])
            if s.get_ints(["mode"])[0] == 0 and fs < 0:
                stuck += 1
                assert x > 2e-4 and v == 0.0
                assert tau <= (r_m * xi * (fs - f0) + t0) * (1 + 1e-9)
        assert stuck > 50


@pytest.mark.parametrize(
    "values, names",
    [
        ({"lead": 0.0}, ["lead"]),
        ({"flank_angle": math.pi / 2}, ["flank_angle"]),
        ({"end_stops": True, "x_min": 0.1, "x_max": 0.05}, ["x_min", "x_max"]),
        ({"end_stops": True, "k_stop": 0.0}, ["k_stop"]),
        ({"end_stops": True, "c_stop": -1.0}, ["c_stop"]),
    ],
    ids=["lead=0", "flank=pi/2", "x_min>x_max", "k_stop=0", "c_stop<0"],
)
def test_bad_parameters_are_errors_naming_them(unzipped, values, names):
    with Slave(unzipped[BASIC]) as s:
        s.fmu.setupExperiment()
        s.set(**values)
        s.fmu.enterInitializationMode()
        with pytest.raises(FMICallException) as info:
            s.fmu.exitInitializationMode()
        assert info.value.status == ERROR
        text = "\n".join(s.log.errors())
        for name in names:
            assert f"{name} =" in text, text


def test_lead_angle_cannot_be_set(unzipped):
    """lead_angle is a calculated parameter: fmi2SetReal refuses it, naming the variable."""
    with Slave(unzipped[BASIC]) as s:
        s.fmu.setupExperiment()
        with pytest.raises(FMICallException):
            s.set(lead_angle=0.1)
        assert any("lead_angle" in m for m in s.log.errors()), s.log.text()
