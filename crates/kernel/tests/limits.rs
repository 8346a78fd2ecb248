//! The size limits against the models: no mode of any model (with its end stops on) has more
//! event functions than `MODE_EVENTS`, and every event has a restart slot below
//! `EventKind::SLOTS`.

use leadscrew_kernel::data::NG;
use leadscrew_kernel::{EventKind, Excitation, Kernel, Mode, MODE_EVENTS, NY};
use leadscrew_models::values::Values;
use leadscrew_models::{defs, vr, ModelKind};

#[test]
fn every_mode_fits_the_limits() {
    let mut largest = 0;
    for &kind in ModelKind::ALL {
        let mut v = Values::start(kind);
        v.real[vr::DELTA_N as usize] = 1e-2;
        // with the end stops on, whose events every mode has besides its own
        v.boolean[vr::END_STOPS as usize] = true;
        let k = Kernel::new(defs::build(kind, &v).expect("defaults are valid"));
        let ng = k.md.ng;
        let exc = Excitation {
            t0: 0.0,
            theta: [0.01, 1.0, 0.0],
            load: [-20.0, 0.0],
            torque: [0.0; 2],
        };
        let y = [0.0; NY];
        for code in 0..3usize.pow(ng as u32) {
            let mut slip = [0i8; NG];
            let mut c = code;
            for s in slip.iter_mut().take(ng) {
                *s = [0, 1, -1][c % 3];
                c /= 3;
            }
            for flank in [1i8, 0, -1] {
                for side in [1i8, 0, -1] {
                    for (implied, stop) in [0u8, 1]
                        .into_iter()
                        .flat_map(|i| (-2i8..=2).map(move |s| (i, s)))
                    {
                        let mode = Mode {
                            slip,
                            flank,
                            side,
                            implied,
                            stop,
                        };
                        let info = k.mode_info(0.0, &y, mode, &exc);
                        assert!(
                            info.nev <= MODE_EVENTS,
                            "{kind:?} {mode:?}: {} event functions",
                            info.nev
                        );
                        largest = largest.max(info.nev);
                        for e in &info.events[..info.nev] {
                            assert!(e.restart_slot() < EventKind::SLOTS, "{e:?}");
                        }
                    }
                }
            }
        }
    }
    // the bound is reached: it is not looser than it need be
    assert_eq!(largest, MODE_EVENTS);
}
