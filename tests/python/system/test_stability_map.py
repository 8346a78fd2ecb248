"""The stability map: the linear boundary of examples/stability.md against FMU runs, a mini
sweep on a Dask LocalCluster with one FMU instance per task."""

import math

import numpy as np
import pytest

import stability_map as M
from fmus import Unpacked


@pytest.fixture(scope="module")
def unpacked(fmus):
    u = Unpacked(fmus["LeadScrewBasic"])
    yield u
    u.cleanup()


@pytest.fixture(scope="module")
def p(unpacked):
    return M.parameters(unpacked)


def test_steady_sliding_closed_form_matches_the_fmu(unpacked, p):
    """A stable point: the FMU settles on the coupling torque G(omega) of section 2, N < 0."""
    omega, c = 20.0, 1e-3
    q = {**p, "c": c}
    _, _, tau, _, sn = M.steady(q, omega, M.F_LOAD)
    assert sn == -1.0
    inst = unpacked.instance(
        "steady", start_values=M.run_values(q, omega, -tau / q["k"], omega * 1.05))
    for k in range(300):
        inst.slave.doStep(k * 1e-3, 1e-3)
    tau_fmu, n_fmu, w = inst.get(["tau_coupling", "N", "omega"])
    inst.free()
    assert tau_fmu == pytest.approx(tau, rel=1e-5)
    assert w == pytest.approx(omega, rel=1e-5)
    assert n_fmu < 0


def test_linear_boundary_does_not_depend_on_k(p):
    for omega in (0.3, 2.0, 6.0):
        a = M.c_critical({**p, "k": 1.0}, omega)
        b = M.c_critical({**p, "k": 100.0}, omega)
        assert a == pytest.approx(b, rel=1e-12)
    assert M.c_critical(p, 1.0) == pytest.approx(0.0154, rel=0.01)


def test_mini_sweep_on_dask_agrees_with_the_linear_prediction(unpacked, p):
    """3 x 3 points, each at least a factor 3 in c away from c_crit(omega): stick-slip below
    the boundary, stable above, computed as one Dask task per point on 2 workers."""
    omegas = np.array([0.5, 2.0, 5.0])
    cs = np.array([3e-5, 1.5e-3, 0.1])
    cc = np.array([M.c_critical(p, w) for w in omegas])
    near = (cs[:, None] < 3 * cc[None, :]) & (cs[:, None] > cc[None, :] / 3)
    assert not near.any(), "the test grid must stay away from the boundary"
    sp = M.spec(unpacked)
    with M.cluster(2) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        classes, _ = M.sweep(client, sp, omegas, cs, "sliding", t_end=0.2)
    expected = np.where(cs[:, None] > cc[None, :], M.STABLE, M.STICK_SLIP)
    assert (classes == expected).all(), (classes, expected)
    assert (expected == M.STABLE).any() and (expected == M.STICK_SLIP).any()


def test_breakaway_sticks_where_linear_theory_says_stable(unpacked, p):
    """The subcritical side: at c = 1e-4 and 20 rad/s steady sliding is linearly stable
    (c_crit < 0) and a small kick decays, yet a start from breakaway ends in stick-slip."""
    omega, c = 20.0, 1e-4
    assert M.c_critical(p, omega) < c
    sp = M.spec(unpacked)
    assert M.run_point(sp, omega, c, "sliding") == M.STABLE
    assert M.run_point(sp, omega, c, "breakaway") == M.STICK_SLIP
    assert M.restick_linear({**p, "c": c}, omega)
    assert not math.isnan(M.c_breakaway_linear(p, omega))


@pytest.mark.parametrize("omega, c", [(5.0, 1e-3), (3.0, 3e-3)])
def test_decay_rate_and_frequency_are_those_of_the_linearisation(unpacked, p, omega, c):
    """A 2 % speed kick from steady sliding decays as exp(-G'/(2 I_e) t) with the damped
    frequency sqrt(k/I_e - (G'/(2 I_e))^2) (examples/stability.md, section 3)."""
    q = {**p, "c": c}
    _, _, tau, i_eff, _ = M.steady(q, omega, M.F_LOAD)
    sigma = M.effective_damping(q, omega) / (2.0 * i_eff)
    w_d = math.sqrt(q["k"] / i_eff - sigma**2)
    inst = unpacked.instance(
        "decay", start_values=M.run_values(q, omega, -tau / q["k"], omega * 1.02))
    h, n = 1e-4, 1500
    w = np.empty(n)
    for k in range(n):
        inst.slave.doStep(k * h, h)
        w[k] = inst.get(["omega"])[0] - omega
    inst.free()
    t = (np.arange(n) + 1) * h
    a = np.abs(w)
    peaks = [i for i in range(1, n - 1) if a[i] >= a[i - 1] and a[i] >= a[i + 1] and a[i] > 1e-9]
    rate = np.polyfit(t[peaks], np.log(a[peaks]), 1)[0]
    period = 2.0 * np.mean(np.diff(t[peaks]))
    assert rate == pytest.approx(-sigma, rel=0.01)
    assert 2.0 * math.pi / period == pytest.approx(w_d, rel=0.01)
