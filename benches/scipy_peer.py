#!/usr/bin/env python3
"""The peer of the FMU benchmark: the basic lead screw model (book Sect. 5.3) in stick-slip,
written the way a researcher would without the FMU: scipy.integrate.solve_ivp (DOP853) on the
reduced equation (5.18), with terminal events for slip stop, breakaway and flank change, and
the integrator restarted in the new mode after each event.

Written from the physics of docs/physics.md only (not from the Rust code): the Tustin law §2.1,
xi §1.3, the reduced equation (5.18) and N (5.19) as corrected §4.1 (§10.1), the breakaway
trials §5.5:

    slipping in direction s = +-1 on flank sigma = sgn N (both held between events):
        mu_s = mu(v_s) s sigma,  v_s = r_m omega / cos(lambda),
        mu(v) = mu1 + mu2 (exp(-|v|/v0) - 1) + mu3 |v|                          (5.1)
        xi = (mu_s - tan l) / (1 + mu_s tan l)                                   (5.11)
        (I - r_m^2 tan l xi m) theta'' + k theta + (c - r_m^2 tan l xi c_x) theta'
            = k theta_i - r_m xi (R - F0 s) - T0 s                               (5.18)
        N = [(R - F0 s) I - I c_x r_m tan l theta' + m r_m tan l (k (theta - theta_i)
             + c theta' + T0 s)] / [(cos l + mu_s sin l)(I - r_m^2 tan l xi m)]
      events: omega s -> 0 (slip stop), N sigma -> 0 (flank change), effective inertia -> 0
      (Painleve: reported, not simulated).
    stuck (omega = 0 held): the breakaway accelerations a+ / a- (the numerator of (5.18) at
      omega = 0 with s = +1 / -1, mu = mu(0) and the flank of the N of that trial); the drive
      breaks away forward when a+ rises through 0, backward when a- falls through 0.
    at a slip stop: a+ > 0 -> slip forward, a- < 0 -> slip backward, neither -> stick.

Scenario (as the Rust benchmark's "stick-slip"): the FMU's default parameters, theta_i = omega_in t
with omega_in = 2 rad/s, R = F_load = -50 N, from rest at theta = 0, for 10 s.

Usage:
    venv/bin/python benches/scipy_peer.py [--rtol 1e-10] [--atol A] [--reps 3] [--t-end 10]
        [--grid 0.001] [--json]

Prints a human-readable summary, or with --json one JSON object (what benches/fmu_bench.rs
reads): median wall time of the timed runs (no dense output), right-hand-side evaluations,
events, the state at t_end, the event times, and theta on the grid (from an extra, untimed run
with t_eval). atol defaults to rtol * 1e-3 rad (the FMU's absolute scale of theta is 1e-3 rad).
"""

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

# ------------------------------------------------------------------ parameters (FMU defaults)
R_M = 0.005
LAMBDA = 0.06357618167828312
I = 2e-6
M = 5.0
K = 100.0
C = 1e-4
T0 = 0.005
C_X = 10.0
F0 = 2.0
MU1 = 0.2  # value at rest (mu_coulomb)
MU2 = 0.08  # Stribeck drop (mu_stribeck)
MU3 = 0.002  # viscous slope, s/m (mu_viscous)
V0 = 0.005  # Stribeck velocity, m/s

OMEGA_IN = 2.0
LOAD = -50.0

TL = math.tan(LAMBDA)
CL = math.cos(LAMBDA)
SL = math.sin(LAMBDA)
RT = R_M * TL  # x = RT theta


def mu_of(speed):
    """mu at sliding speed `speed` = s v_s (s held by the mode)."""
    return MU1 + MU2 * (math.exp(-speed / V0) - 1.0) + MU3 * speed


def slip_terms(theta, omega, t, s, sigma, mu):
    """theta'' and N while slipping in direction s on flank sigma with coefficient mu."""
    mu_s = mu * s * sigma
    xi = (mu_s - TL) / (1.0 + mu_s * TL)
    i_eff = I - R_M * R_M * TL * xi * M
    th_i = OMEGA_IN * t
    num = (K * (th_i - theta) - (C - R_M * R_M * TL * xi * C_X) * omega
           - R_M * xi * (LOAD - F0 * s) - T0 * s)
    n_num = ((LOAD - F0 * s) * I - I * C_X * RT * omega
             + M * RT * (K * (theta - th_i) + C * omega + T0 * s))
    normal = n_num / ((CL + mu_s * SL) * i_eff)
    return num / i_eff, normal, i_eff


def breakaway(theta, t, s):
    """Breakaway acceleration numerator a_s (sign of the acceleration; I_eff > 0 checked by the
    slip-phase event) for slipping from rest in direction s, with the flank of that trial."""
    th_i = OMEGA_IN * t
    # sign of N at omega = 0: the denominator is positive where the model is well-posed
    n_num = (LOAD - F0 * s) * I + M * RT * (K * (theta - th_i) + T0 * s)
    sigma = 1.0 if n_num >= 0.0 else -1.0
    mu_s = MU1 * s * sigma
    xi = (mu_s - TL) / (1.0 + mu_s * TL)
    return K * (th_i - theta) - R_M * xi * (LOAD - F0 * s) - T0 * s


def flank_at(theta, omega, t, s):
    """The consistent flank for slipping in direction s at this state: try both signs."""
    mu = mu_of(s * R_M * omega / CL)
    found = []
    for sigma in (1.0, -1.0):
        _, normal, i_eff = slip_terms(theta, omega, t, s, sigma, mu)
        if i_eff > 0.0 and normal * sigma >= 0.0:
            found.append(sigma)
    if not found:
        raise RuntimeError(f"kinematic constraint instability at t = {t}: no consistent N")
    return found[0]


def make_slip(s, sigma):
    def rhs(t, y):
        theta, omega = y
        mu = mu_of(s * R_M * omega / CL)
        acc, _, _ = slip_terms(theta, omega, t, s, sigma, mu)
        return (omega, acc)

    def stop(t, y):
        return s * y[1]

    def flank(t, y):
        mu = mu_of(s * R_M * y[1] / CL)
        return sigma * slip_terms(y[0], y[1], t, s, sigma, mu)[1]

    def painleve(t, y):
        mu = mu_of(s * R_M * y[1] / CL)
        return slip_terms(y[0], y[1], t, s, sigma, mu)[2]

    for e in (stop, flank, painleve):
        e.terminal = True
        e.direction = -1
    return rhs, [stop, flank, painleve]


def stick_rhs(t, y):
    return (0.0, 0.0)


def ev_fwd(t, y):
    return -breakaway(y[0], t, 1.0)


def ev_bwd(t, y):
    return breakaway(y[0], t, -1.0)


for _e in (ev_fwd, ev_bwd):
    _e.terminal = True
    _e.direction = -1


def after_rest(theta, t):
    """The mode from rest (start, or a slip stop): +1 / -1 slip, 0 stick."""
    ap = breakaway(theta, t, 1.0)
    am = breakaway(theta, t, -1.0)
    if ap > 0.0 and am < 0.0:
        raise RuntimeError(f"ambiguous breakaway at t = {t}")
    if ap > 0.0:
        return 1.0
    if am < 0.0:
        return -1.0
    return 0.0


def simulate(rtol, atol, t_end, grid=None):
    """One run. Returns (theta_end, omega_end, nfev, event times, theta on the grid)."""
    t, y = 0.0, np.array([0.0, 0.0])
    s = after_rest(y[0], t)
    sigma = flank_at(y[0], y[1], t, s) if s != 0.0 else 1.0
    nfev = 0
    events = []
    grid_theta = []
    gi = 0
    while t < t_end:
        if s == 0.0:
            rhs, evs = stick_rhs, [ev_fwd, ev_bwd]
        else:
            rhs, evs = make_slip(s, sigma)
        t_eval = None
        if grid is not None:
            j = gi
            while j < len(grid) and grid[j] <= t_end:
                j += 1
            t_eval = grid[gi:j]
            t_eval = t_eval[t_eval >= t]
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                        events=evs, t_eval=t_eval)
        nfev += sol.nfev
        if sol.status == -1:
            raise RuntimeError(sol.message)
        if grid is not None and len(sol.t):
            grid_theta.extend(sol.y[0].tolist())
            gi += len(sol.t)
        if sol.status == 0:
            t, y = t_end, sol.y[:, -1]
            break
        # which event fired (the earliest)
        fired = min((te[0], i) for i, te in enumerate(sol.t_events) if len(te))
        t = fired[0]
        y = sol.y_events[fired[1]][0].copy()
        events.append(t)
        if s == 0.0:
            s = 1.0 if fired[1] == 0 else -1.0
            sigma = flank_at(y[0], 0.0, t, s)
        elif fired[1] == 0:  # slip stop
            y[1] = 0.0
            s = after_rest(y[0], t)
            if s != 0.0:
                sigma = flank_at(y[0], 0.0, t, s)
        elif fired[1] == 1:  # flank change
            sigma = -sigma
        else:
            raise RuntimeError(f"kinematic constraint instability at t = {t}")
        # grid points passed before the event are done; the ones at the event time are redone
        if grid is not None:
            while gi > 0 and grid[gi - 1] >= t:
                gi -= 1
                grid_theta.pop()
    return y[0], y[1], nfev, events, grid_theta


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rtol", type=float, default=1e-10)
    ap.add_argument("--atol", type=float, default=None)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--grid", type=float, default=0.001,
                    help="spacing of the theta grid of the untimed accuracy run (0: none)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    atol = a.atol if a.atol is not None else a.rtol * 1e-3
    walls = []
    out = None
    for _ in range(max(1, a.reps)):
        t0 = time.perf_counter()
        out = simulate(a.rtol, atol, a.t_end)
        walls.append(time.perf_counter() - t0)
    theta, omega, nfev, events, _ = out
    grid_theta = []
    if a.grid > 0:
        n = int(round(a.t_end / a.grid))
        grid = np.array([(i + 1) * a.grid for i in range(n)])
        _, _, _, _, grid_theta = simulate(a.rtol, atol, a.t_end, grid)
    res = {
        "rtol": a.rtol,
        "atol": atol,
        "t_end": a.t_end,
        "walls": walls,
        "wall_median": statistics.median(walls),
        "nfev": nfev,
        "events": len(events),
        "theta_end": theta,
        "omega_end": omega,
        "event_times": events,
        "grid": a.grid,
        "grid_theta": grid_theta,
    }
    if a.json:
        json.dump(res, sys.stdout)
        print()
    else:
        print(f"scipy DOP853 rtol {a.rtol:g} atol {atol:g}: median {res['wall_median']:.3f} s "
              f"over {len(walls)} runs, {nfev} RHS evaluations, {len(events)} events, "
              f"theta({a.t_end:g}) = {theta:.15g} rad, omega = {omega:.15g} rad/s")


if __name__ == "__main__":
    main()
