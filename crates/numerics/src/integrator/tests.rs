//! Tests of the DOP853 path against closed forms (the harmonic oscillator y'' = −y).

use super::dop853::{dense, step, Stages};
use super::*;
use std::f64::consts::PI;

/// State and event capacities of the test ODEs (those of the lead screw kernel).
const NY: usize = 8;
const NEV: usize = 16;

/// y0' = y1, y1' = −y0: y = (cos t, −sin t) from (1, 0). Event 0: y0 (falls through 0 at
/// π/2); event 1: y0 + 2 (never crosses).
struct Osc {
    nev: usize,
}

impl Ode<NY, NEV> for Osc {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64; NY], dy: &mut [f64; NY]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
    fn nev(&self) -> usize {
        self.nev
    }
    fn events(&mut self, _t: f64, y: &[f64; NY], g: &mut [f64; NEV]) {
        g[0] = y[0];
        g[1] = y[0] + 2.0;
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
}

fn start() -> [f64; NY] {
    let mut y = [0.0; NY];
    y[0] = 1.0;
    y
}

/// The DOP853 path of `advance` (whatever `DOP853_BELOW` is).
#[allow(clippy::too_many_arguments)]
fn dop853(
    integ: &mut Integrator,
    ode: &mut Osc,
    t: &mut f64,
    y: &mut [f64; NY],
    t_end: f64,
    rtol: f64,
    fresh: bool,
    step_limit: u64,
) -> Stop {
    integ.advance_dop853(
        ode,
        t,
        y,
        t_end,
        rtol,
        if fresh { Start::Fresh } else { Start::Continue },
        step_limit,
        &mut Carry::default(),
    )
}

fn exact_error(t: f64, y: &[f64; NY]) -> f64 {
    (y[0] - t.cos()).abs().max((y[1] + t.sin()).abs())
}

/// The global error at t = 1 of `m` fixed DOP853 steps of 1/m.
fn fixed_steps(m: usize) -> f64 {
    let mut ode = Osc { nev: 0 };
    let h = 1.0 / m as f64;
    let mut y = start();
    let mut k: Stages<NY> = [[0.0; NY]; 16];
    ode.rhs(0.0, &y, &mut k[0]);
    let mut y1 = [0.0; NY];
    for j in 0..m {
        let t0 = j as f64 * h;
        let t1 = (j + 1) as f64 * h;
        step(&mut ode, 1.0, t0, t1, h, &y, &mut k, &mut y1);
        y = y1;
        let y1c = y1;
        ode.rhs(t1, &y1c, &mut k[0]);
    }
    exact_error(1.0, &y)
}

#[test]
fn dop853_is_of_order_8() {
    // (errors from 5e-8 down to 3e-14, well above round-off)
    for (m1, m2) in [(1, 2), (2, 4), (3, 6)] {
        let (e1, e2) = (fixed_steps(m1), fixed_steps(m2));
        assert!(e2 > 1e-14, "errors {e1:e} {e2:e}");
        let order = (e1 / e2).log2();
        assert!(
            (7.5..8.5).contains(&order),
            "observed order {order}: {e1:e} {e2:e}"
        );
    }
}

/// The largest error of the dense output of one step of h from t = 0, over θ in (0, 1).
fn dense_error(h: f64) -> f64 {
    let mut ode = Osc { nev: 0 };
    let y = start();
    let mut k: Stages<NY> = [[0.0; NY]; 16];
    ode.rhs(0.0, &y, &mut k[0]);
    let mut y1 = [0.0; NY];
    step(&mut ode, 1.0, 0.0, h, h, &y, &mut k, &mut y1);
    let y1c = y1;
    ode.rhs(h, &y1c, &mut k[12]);
    let d = dense(&mut ode, 0.0, h, &y, &y1, &mut k);
    let mut worst: f64 = 0.0;
    let mut yt = [0.0; NY];
    for j in 1..20 {
        let t = h * j as f64 / 20.0;
        d.eval(t, &mut yt);
        worst = worst.max(exact_error(t, &yt));
    }
    // and the ends: y0 and y1 exactly
    d.eval(0.0, &mut yt);
    assert_eq!(yt[0], y[0]);
    d.eval(h, &mut yt);
    assert!((yt[0] - y1[0]).abs() <= 1e-15 && (yt[1] - y1[1]).abs() <= 1e-15);
    worst
}

#[test]
fn dop853_dense_output_is_of_order_7() {
    let (e1, e2) = (dense_error(1.0), dense_error(0.5));
    assert!(e2 > 1e-14, "errors {e1:e} {e2:e}");
    let order = (e1 / e2).log2();
    // a local error O(h^8) of an interpolant of order 7
    assert!(order >= 7.0, "observed order {order}: errors {e1:e} {e2:e}");
}

#[test]
fn dop853_locates_an_event() {
    let rtol = 1e-12;
    let mut ode = Osc { nev: 2 };
    let mut integ = Integrator::default();
    let mut t = 0.0;
    let mut y = start();
    let stop = dop853(
        &mut integ, &mut ode, &mut t, &mut y, 3.0, rtol, true, 100_000,
    );
    assert_eq!(stop, Stop::Event { index: 0 });
    // just past the crossing of the interpolant: g < 0, within the event tolerance (|g'| = 1)
    assert!(
        y[0] < 0.0 && -y[0] <= 2.0 * event_tolerance(t),
        "g = {:e}",
        y[0]
    );
    // the crossing itself is cos t = 0 at π/2, to the accuracy of the solution
    assert!((t - PI / 2.0).abs() < 1e-10, "t − π/2 = {:e}", t - PI / 2.0);
    assert!(t >= PI / 2.0 - 1e-10);
    // f(0, y0), one in hinit, 12 per accepted step, 11 per rejected one, and three extra
    // evaluations for the dense output of the one step with a sign change
    assert_eq!(
        integ.stats.rhs,
        1 + 1 + 12 * integ.stats.steps + 11 * integ.stats.rejected + 3
    );
}

#[test]
fn dop853_carry_is_a_fresh_evaluation() {
    let rtol = 1e-11;
    let mut ode = Osc { nev: 2 };
    let mut integ = Integrator::default();
    let mut carry = Carry::default();
    let (mut t, mut y) = (0.0, start());
    let stop = integ.advance_dop853(
        &mut ode,
        &mut t,
        &mut y,
        1.3,
        rtol,
        Start::Fresh,
        100_000,
        &mut carry,
    );
    assert_eq!(stop, Stop::Reached);
    assert_eq!(t, 1.3);
    assert!(carry.valid && carry.t == t && carry.y == y);
    let mut k1 = [0.0; NY];
    ode.rhs(t, &y, &mut k1);
    let mut g = [0.0; NEV];
    ode.events(t, &y, &mut g);
    assert!(carry
        .k1
        .iter()
        .zip(&k1)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(carry.g[..2]
        .iter()
        .zip(&g)
        .all(|(a, b)| a.to_bits() == b.to_bits()));

    // The next call from the carry and from scratch: the same trajectory, one evaluation less.
    let (mut integ2, mut t2, mut y2) = (integ, t, y);
    let stop = integ.advance_dop853(
        &mut ode,
        &mut t,
        &mut y,
        1.5,
        rtol,
        Start::Continue,
        100_000,
        &mut carry,
    );
    let stop2 = integ2.advance_dop853(
        &mut ode,
        &mut t2,
        &mut y2,
        1.5,
        rtol,
        Start::Continue,
        100_000,
        &mut Carry::default(),
    );
    assert_eq!(stop, Stop::Reached);
    assert_eq!(stop2, Stop::Reached);
    assert_eq!(t.to_bits(), t2.to_bits());
    assert!(y.iter().zip(&y2).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(integ.h.to_bits(), integ2.h.to_bits());
    assert_eq!(integ.stats.steps, integ2.stats.steps);
    assert_eq!(integ.stats.rhs + 1, integ2.stats.rhs);
    assert_eq!(integ.stats.event_evals + 1, integ2.stats.event_evals);
    assert!(exact_error(t, &y) < 1e-9);
}

#[test]
fn dop853_is_accurate_over_ten_periods() {
    let rtol = 1e-12;
    let mut ode = Osc { nev: 0 };
    let mut integ = Integrator::default();
    let (mut t, mut y) = (0.0, start());
    let t_end = 20.0 * PI;
    let stop = dop853(
        &mut integ, &mut ode, &mut t, &mut y, t_end, rtol, true, 1_000_000,
    );
    assert_eq!(stop, Stop::Reached);
    assert_eq!(t, t_end);
    let err = exact_error(t_end, &y);
    assert!(err < 100.0 * rtol, "error {err:e}, {:?}", integ.stats);
    // the 8th order shows: a 5th-order method needs thousands of steps here
    assert!(integ.stats.steps < 1500, "{:?}", integ.stats);
}

#[test]
fn dop853_step_limit() {
    let mut ode = Osc { nev: 0 };
    let mut integ = Integrator::default();
    let (mut t, mut y) = (0.0, start());
    let stop = dop853(&mut integ, &mut ode, &mut t, &mut y, 100.0, 1e-12, true, 5);
    assert_eq!(stop, Stop::Budget);
    assert_eq!(integ.stats.steps + integ.stats.rejected, 5);
    assert!(t > 0.0 && t < 100.0 && exact_error(t, &y) < 1e-10);
}

/// Illinois keeps its contract (f(a) ≥ 0 > f(b), b − a ≤ tol, the root inside) on smooth
/// decreasing functions, and closes the bracket in a few evaluations on an affine function,
/// whose root the first secant hits exactly (a breakaway function at rest is affine in t; it
/// took 40 bisections before).
#[test]
fn illinois_brackets_roots_and_closes_on_affine_functions() {
    let tol = 8.0 * f64::EPSILON;
    let cases: [(&dyn Fn(f64) -> f64, f64); 3] = [
        (&|x: f64| 0.375 - x, 0.375),
        (&|x: f64| (0.3 - x).powi(3), 0.3),
        (&|x: f64| (-(x * 4.0)).exp() - 0.5, 0.25 * 2f64.ln()),
    ];
    for (k, (f, root)) in cases.iter().enumerate() {
        let mut n = 0;
        let (a, b) = illinois(
            |x| {
                n += 1;
                f(x)
            },
            (0.0, f(0.0)),
            (1.0, f(1.0)),
            tol,
            200,
        );
        assert!(
            f(a) >= 0.0 && f(b) < 0.0 && b - a <= tol,
            "case {k}: ({a}, {b})"
        );
        assert!(
            a - tol <= *root && *root <= b + tol,
            "case {k}: root {root} not in ({a}, {b})"
        );
        if k == 0 {
            assert!(n <= 3, "affine function: {n} evaluations");
        }
    }
}

/// Restart hints, for both methods: a restart after an event of kind `slot` records the first
/// accepted step (scaled by the controller's verdict, within [0.5, 2]) in that slot alone; the
/// next restart of that kind takes the hint as its first step, without `hinit`'s trial
/// evaluation; a fresh start neither reads nor writes hints; a first step truncated at the end
/// of the call leaves the hint alone.
#[test]
fn restart_hints_start_the_next_restart_of_their_kind() {
    for rtol in [1e-10, 1e-5] {
        let mut integ = Integrator::default();
        let (mut t, mut y) = (0.0, start());
        let go = |integ: &mut Integrator, t: &mut f64, y: &mut [f64; NY], t_end, start, limit| {
            integ.advance_carried(
                &mut Osc { nev: 2 },
                t,
                y,
                t_end,
                rtol,
                start,
                limit,
                &mut Carry::default(),
            )
        };
        assert_eq!(
            go(&mut integ, &mut t, &mut y, 0.5, Start::Fresh, 1000),
            Stop::Reached
        );
        assert!(
            integ.hints.iter().all(|h| *h == 0.0),
            "fresh start wrote a hint"
        );

        // a restart of kind 3 whose first step is truncated (the call ends within it)
        let t_short = t + 1e-9;
        assert_eq!(
            go(&mut integ, &mut t, &mut y, t_short, Start::After(3), 1000),
            Stop::Reached
        );
        assert!(
            integ.hints.iter().all(|h| *h == 0.0),
            "truncated step wrote a hint"
        );

        // a restart of kind 3 that steps: its first accepted step becomes the hint
        assert_eq!(
            go(&mut integ, &mut t, &mut y, 1.0, Start::After(3), 1000),
            Stop::Reached
        );
        let hint = integ.hints[3];
        assert!(hint > 0.0, "rtol {rtol}: no hint");
        assert!(integ
            .hints
            .iter()
            .enumerate()
            .all(|(k, h)| k == 3 || *h == 0.0));

        // the next restart of kind 3 starts with the hint: one attempted step moves t by it
        // (accepted: the oscillator is as smooth as before)
        let mut probe = integ;
        let (mut tp, mut yp) = (t, y);
        let limit = probe.stats.steps + probe.stats.rejected + 1;
        assert_eq!(
            go(&mut probe, &mut tp, &mut yp, 2.0, Start::After(3), limit),
            Stop::Budget
        );
        assert_eq!(
            probe.stats.rejected, integ.stats.rejected,
            "rtol {rtol}: hint rejected"
        );
        // (the hint, shortened to a whole number of equal steps to the end of the call)
        let expected = (2.0 - t) / ((2.0 - t) / hint).ceil();
        assert!(
            ((tp - t) - expected).abs() <= 4.0 * f64::EPSILON * t,
            "rtol {rtol}: first step {} is not the hint {hint} (evened to {expected})",
            tp - t
        );
        // one f(t, y) and the step's stages, no trial stage of hinit
        let stages = if rtol <= DOP853_BELOW { 12 } else { 6 };
        assert_eq!(probe.stats.rhs - integ.stats.rhs, 1 + stages, "rtol {rtol}");
        // while a fresh start from the same state evaluates hinit's trial stage
        let mut fresh = integ;
        let (mut tf, mut yf) = (t, y);
        let limit = fresh.stats.steps + fresh.stats.rejected + 1;
        let _ = go(&mut fresh, &mut tf, &mut yf, 2.0, Start::Fresh, limit);
        assert_eq!(fresh.stats.rhs - integ.stats.rhs, 2 + stages, "rtol {rtol}");
        // and an unknown slot is a fresh start
        let mut other = integ;
        let (mut to, mut yo) = (t, y);
        let _ = go(
            &mut other,
            &mut to,
            &mut yo,
            2.0,
            Start::After(HINTS),
            limit,
        );
        assert_eq!(other.stats.rhs, fresh.stats.rhs, "rtol {rtol}");
        assert_eq!(other.hints, integ.hints);

        // the hinted runs are as accurate as the rest
        assert!(exact_error(t, &y) < 1e3 * rtol, "rtol {rtol}");
    }
}

/// The oscillator y0 = cos(t − t_s) with one event function, g = c − y0: y0 rises above c only
/// for |t − t_s| < acos(c), a window far shorter than the steps at a loose tolerance, so g is
/// positive at both ends of the step that holds the window. Its slope is dg/dt = −y0′ = −y1
/// (given to the integrator only when `slopes` is set).
struct Peak {
    c: f64,
    slopes: bool,
}

impl Ode<NY, NEV> for Peak {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64; NY], dy: &mut [f64; NY]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }
    fn nev(&self) -> usize {
        1
    }
    fn events(&mut self, _t: f64, y: &[f64; NY], g: &mut [f64; NEV]) {
        g[0] = self.c - y[0];
    }
    fn scale(&self, _i: usize) -> f64 {
        1.0
    }
    fn event_slopes(&mut self, _t: f64, _y: &[f64; NY], dy: &[f64; NY], dg: &mut [f64; NEV]) {
        dg[0] = if self.slopes { -dy[0] } else { f64::NAN };
    }
}

/// The Hermite test of a step: a dip between positive ends is found where the cubic through
/// the values and slopes goes negative, and not where it stays positive or a slope is unknown.
#[test]
fn hidden_dip_of_the_hermite_cubic() {
    // g(s) = (s − 1/2)² − 0.01 on [0, 1]: g = 0.24 at both ends, slopes ∓1, minimum −0.01 at 1/2
    // (a quadratic, so the cubic is exact)
    let s = hidden_dip(0.24, 0.24, -1.0, 1.0, 0.0).expect("a dip below zero");
    assert!((s - 0.5).abs() < 1e-12, "{s}");
    // the same with the minimum at +0.01: no dip
    assert_eq!(hidden_dip(0.26, 0.26, -1.0, 1.0, 0.0), None);
    // monotone: no interior minimum
    assert_eq!(hidden_dip(1.0, 0.1, -0.5, -1.0, 0.0), None);
    // a dip within the floor (the accuracy of the values) is a touch, not a pair of crossings
    assert_eq!(hidden_dip(0.24, 0.24, -1.0, 1.0, 0.02), None);
    assert!(hidden_dip(0.24, 0.24, -1.0, 1.0, 0.005).is_some());
    // an unknown slope: nothing claimed
    assert_eq!(hidden_dip(0.24, 0.24, f64::NAN, 1.0, 0.0), None);
    // an asymmetric cubic, g(s) = 4 s³ − 6 s² + 2.2 s + 0.03 (0.03 and 0.23 at the ends): its
    // minimum is where 12 s² − 12 s + 2.2 = 0, s = (12 + √38.4) / 24, at g ≈ −0.0076
    let g = |s: f64| 4.0 * s * s * s - 6.0 * s * s + 2.2 * s + 0.03;
    let dg = |s: f64| 12.0 * s * s - 12.0 * s + 2.2;
    let s = hidden_dip(g(0.0), g(1.0), dg(0.0), dg(1.0), 0.0).expect("a dip");
    let exact = (12.0 + 38.4f64.sqrt()) / 24.0;
    assert!(
        (s - exact).abs() < 1e-12 && g(exact) < 0.0,
        "{s} against {exact}"
    );
}

/// Two crossings inside one step: found and located with the slopes at the tolerances of
/// DOP853 (rtol ≤ `DOP853_BELOW`, where the dense output confirms the dip), whatever the steps
/// hit; without the slopes the same run steps over them (the sign test at the step's ends
/// cannot see an even number of changes).
#[test]
fn a_pair_of_crossings_inside_one_step_is_found() {
    // window |t − 1| < acos(c) ≈ 0.1 s, dip depth 5e-3: deeper than the Hermite cubic's error
    // h⁴/384 · max|g⁗| ≈ 1.1e-3 for the 0.8 s steps DOP853 takes at rtol 1e-6
    let c: f64 = 0.995;
    let t_s: f64 = 1.0;
    let first = t_s - c.acos();
    for rtol in [1e-6, 1e-8, 1e-10] {
        for slopes in [true, false] {
            let mut ode = Peak { c, slopes };
            let mut integ = Integrator::default();
            let mut y = [0.0; NY];
            y[0] = t_s.cos(); // y0 = cos(t − t_s) from t = 0
            y[1] = t_s.sin();
            let mut t = 0.0;
            let stop = integ.advance(&mut ode, &mut t, &mut y, 3.0, rtol, true, 1_000_000);
            if slopes {
                assert_eq!(stop, Stop::Event { index: 0 }, "rtol {rtol}");
                // g = c − cos(t − t_s) crosses with slope sin(acos c) ≈ 0.1: an error of rtol in
                // y0 moves the crossing by rtol / 0.1
                assert!(
                    (t - first).abs() < 100.0 * rtol,
                    "rtol {rtol}: located at {t}, the crossing is at {first}"
                );
            } else if rtol == 1e-6 {
                // the point of the test: at this tolerance the steps are longer than the window
                assert_eq!(stop, Stop::Reached, "rtol {rtol}: the sign test alone");
            }
        }
    }
}
