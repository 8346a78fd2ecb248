//! The kernel's fast paths against its general forms, for every model: the all-slipping closed
//! form of the right-hand side, the event functions and the outputs against the general solve,
//! and the cached affine breakaway functions of a frozen mode against the trial solves.

use leadscrew_kernel::data::NG;
use leadscrew_kernel::{trial_slot, EventKind, Excitation, Kernel, Mode, NEV, NY};
use leadscrew_models::values::Values;
use leadscrew_models::{defs, vr, ModelKind};

/// The streamlined right-hand side of slipping modes equals the general solve, for every
/// model, every slip-direction combination and both flanks, without and with end stops in each
/// of their states, at pseudo-random states.
#[test]
fn rhs_slipping_equals_general_solve() {
    // (also: the event functions from the closed form's contact quantities)
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    // with the end stops off, and on (limits within the random positions) in each of their states
    let cases = [
        (false, 0i8),
        (true, 0),
        (true, 1),
        (true, 2),
        (true, -1),
        (true, -2),
    ];
    for (&kind, (on, stop)) in ModelKind::ALL
        .iter()
        .flat_map(|k| cases.iter().map(move |c| (k, *c)))
    {
        let mut v = Values::start(kind);
        v.real[vr::DELTA_N as usize] = 1e-2;
        v.boolean[vr::END_STOPS as usize] = on;
        v.real[vr::X_MIN as usize] = -1e-4;
        v.real[vr::X_MAX as usize] = 1e-4;
        let k = Kernel::new(defs::build(kind, &v).expect("defaults are valid"));
        let ng = k.md.ng;
        for code in 0..(1usize << ng) {
            for flank in [1i8, -1] {
                for side in [1i8, -1] {
                    let mut mode = Mode {
                        slip: [0; NG],
                        flank,
                        side,
                        implied: 0,
                        stop,
                    };
                    for g in 0..ng {
                        mode.slip[g] = if code & (1 << g) != 0 { 1 } else { -1 };
                    }
                    let mut y = [0.0; NY];
                    for x in y.iter_mut() {
                        *x = rnd() * 1e-3;
                    }
                    let exc = Excitation {
                        t0: 0.0,
                        theta: [rnd(), rnd() * 10.0, rnd()],
                        load: [rnd() * 100.0, rnd()],
                        torque: [0.0; 2],
                    };
                    let info = k.mode_info(0.3, &y, mode, &exc);
                    assert!(info.slipping);
                    let mut fast = [0.0; NY];
                    let known = k.rhs_contact(0.3, &y, &info, &exc, &mut fast);
                    assert!(known.is_some(), "{kind:?}: no closed form");
                    // the event functions given the closed form's N and A are those
                    // computed from scratch, bit for bit
                    let (mut ga, mut gb) = ([0.0; NEV], [0.0; NEV]);
                    k.events_with(0.3, &y, &info, &exc, &mut ga, known);
                    k.events(0.3, &y, &info, &exc, &mut gb);
                    for i in 0..info.nev {
                        assert_eq!(
                            ga[i].to_bits(),
                            gb[i].to_bits(),
                            "{kind:?} {mode:?} event {:?}: {} vs {}",
                            info.events[i],
                            ga[i],
                            gb[i]
                        );
                    }
                    let s = k.solve(0.3, &y, &mode, &exc);
                    let d = k.md.d;
                    let mut general = [0.0; NY];
                    general[..d].copy_from_slice(&y[d..2 * d]);
                    general[d..2 * d].copy_from_slice(&s.pdd[..d]);
                    general[2 * d] = s.p_diss;
                    general[2 * d + 1] = s.p_in;
                    // and the outputs from the same closed form
                    let fo = k.outputs_in(0.3, &y, &mode, Some(&info), &exc);
                    let go = k.outputs(0.3, &y, &mode, &exc);
                    for (name, a, b) in [
                        ("N", fo.normal, go.normal),
                        ("F_friction", fo.f_thread, go.f_thread),
                        ("N2", fo.n2, go.n2),
                        ("v_slip", fo.v_s, go.v_s),
                    ] {
                        assert!(
                            (a - b).abs() <= 1e-12 * b.abs().max(1e-9),
                            "{kind:?} {mode:?} output {name}: {a} vs {b}"
                        );
                    }
                    for i in 0..2 * d + 2 {
                        let tol = 1e-12 * general[i].abs().max(1e-9);
                        assert!(
                            (fast[i] - general[i]).abs() <= tol,
                            "{kind:?} {mode:?} component {i}: {} vs {}",
                            fast[i],
                            general[i]
                        );
                    }
                }
            }
        }
    }
}

/// In a frozen mode the cached affine breakaway functions equal `breakaway` (two or three
/// linear solves) over a range of motor angles and loads, for every model and flank.
#[test]
fn frozen_trials_equal_breakaway() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut checked = 0;
    for &kind in ModelKind::ALL {
        let mut v = Values::start(kind);
        v.real[vr::DELTA_N as usize] = 1e-2;
        let k = Kernel::new(defs::build(kind, &v).expect("defaults are valid"));
        let d = k.md.d;
        for flank in [1i8, -1] {
            for _ in 0..20 {
                let mode = Mode {
                    slip: [0; NG],
                    flank,
                    side: flank,
                    implied: 0,
                    stop: 0,
                };
                let mut y = [0.0; NY];
                for x in y[..d].iter_mut() {
                    *x = rnd() * 1e-2;
                }
                let exc = Excitation {
                    t0: 0.0,
                    theta: [rnd() * 0.1, rnd() * 10.0, rnd()],
                    load: [rnd() * 200.0, rnd() * 100.0],
                    torque: [0.0; 2],
                };
                let info = k.mode_info(0.1, &y, mode, &exc);
                if !info.frozen {
                    continue;
                }
                for e in &info.events[..info.nev] {
                    let EventKind::Breakaway(g, dir) = *e else {
                        continue;
                    };
                    let ts = [0.1, 0.0, 0.3, 0.7, 1.5];
                    let exact: Vec<f64> = ts
                        .iter()
                        .map(|&t| k.breakaway(t, &y, &mode, g, dir, &exc))
                        .collect();
                    // the scale of round-off: the largest value, or the forces that the
                    // trial sums, over the smallest inertia (a breakaway function that is
                    // zero but for round-off)
                    let mut big = exact.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                    let m_min = k.md.mass[..k.md.n].iter().fold(f64::MAX, |a, b| a.min(*b));
                    for &t in &ts {
                        let (_, sol) = k.trial(t, &y, &mode, g, dir, &exc);
                        let forces = sol.normal.abs()
                            + exc.load(t).abs()
                            + (k.md.k_coupling * exc.theta_i(t).0).abs();
                        big = big.max(1e-3 * forces / m_min);
                    }
                    for (&t, &x) in ts.iter().zip(&exact) {
                        let c = info.trials[trial_slot(g, dir)].eval(exc.theta_i(t).0, exc.load(t));
                        assert!(
                            (c - x).abs() <= 1e-9 * big,
                            "{kind:?} flank {flank} {e:?} at t = {t}: {c} vs {x}"
                        );
                        checked += 1;
                    }
                }
            }
        }
    }
    assert!(checked > 500, "only {checked} comparisons");
}
