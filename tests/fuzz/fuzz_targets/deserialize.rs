//! Fuzz target: the FMU-state deserializer, `Instance::from_bytes`, for every model.
//!
//! Each input is tried twice per model: as it is (so the magic, version, model-id and checksum
//! checks are exercised), and with its last 8 bytes replaced by the correct FNV-1a checksum of
//! the rest (so that mutations get past the checksum and reach the payload checks: finiteness,
//! ranges, modes, parameter validation, left-over bytes).
//!
//! Properties checked on every input:
//! - `from_bytes` never panics and never reads out of bounds (AddressSanitizer);
//! - a state it accepts serializes to bytes that it accepts again, and that serialize to the same
//!   bytes (the round trip is stable);
//! - an accepted, initialized state whose parameters are the table's start values can be stepped
//!   (the step may fail with an error; it must not panic). Only those: how long a step takes with
//!   extreme but valid parameters is the numerics' business, not the deserializer's.
//!
//! Run (stable toolchain; RUSTC_BOOTSTRAP=1 lets cargo-fuzz's -Z flags through):
//!
//! ```sh
//! cd tests/fuzz
//! mkdir -p corpus/deserialize && cp seeds/deserialize/* corpus/deserialize/
//! RUSTC_BOOTSTRAP=1 nice cargo fuzz run --fuzz-dir . deserialize corpus/deserialize \
//!     -- -max_total_time=600 -timeout=10 -max_len=16384
//! ```
#![no_main]

use leadscrew_fmu::instance::Instance;
use leadscrew_models::table::{Causality, Start};
use leadscrew_models::ModelKind;
use leadscrew_testkit::fnv::with_checksum;
use libfuzzer_sys::fuzz_target;

fn check(kind: ModelKind, bytes: &[u8]) {
    let Ok(inst) = Instance::from_bytes(kind, bytes) else {
        return;
    };
    let again = inst.to_bytes();
    let back = match Instance::from_bytes(kind, &again) {
        Ok(b) => b,
        Err(e) => panic!("{kind:?}: an accepted state re-serializes to rejected bytes: {e:?}"),
    };
    assert_eq!(back.to_bytes(), again, "{kind:?}: round trip not stable");
    let defaults = kind.variables().all(|v| match (v.causality, v.start) {
        (Causality::Parameter, Some(Start::Real(x))) => inst.get_real(v.vr) == Ok(x),
        (Causality::Parameter, Some(Start::Integer(x))) => inst.get_integer(v.vr) == Ok(x as i32),
        (Causality::Parameter, Some(Start::Boolean(x))) => inst.get_boolean(v.vr) == Ok(x),
        _ => true,
    });
    if inst.is_initialized() && defaults {
        let mut inst = inst;
        let t = inst.time();
        let _ = inst.do_step(t, 1e-4);
    }
}

fuzz_target!(|data: &[u8]| {
    for &kind in ModelKind::ALL {
        check(kind, data);
    }
    if data.len() >= 8 {
        let fixed = with_checksum(data.to_vec());
        for &kind in ModelKind::ALL {
            check(kind, &fixed);
        }
    }
});
