//! What every model of the table must have in this crate, checked for each of `ModelKind::ALL`
//! (so a model added to `models.toml` is checked without touching this file): its entry in
//! `defs::model` is its own, its data builds from the table's defaults, and its coordinates are
//! the position and velocity outputs of that model, in the kernel's order.

use leadscrew_kernel::data::{NQ, THETA, X};
use leadscrew_models::defs;
use leadscrew_models::table::{Causality, VarType, Variability};
use leadscrew_models::values::Values;
use leadscrew_models::{vr, ModelKind};
use std::collections::BTreeSet;

#[test]
fn every_model_is_its_own_entry() {
    for &kind in ModelKind::ALL {
        assert_eq!(defs::model(kind).kind, kind, "defs::model({kind:?})");
    }
}

#[test]
fn every_model_builds_from_the_defaults() {
    for &kind in ModelKind::ALL {
        let md = defs::build(kind, &Values::start(kind))
            .unwrap_or_else(|e| panic!("{kind:?}: the defaults of models.toml are rejected: {e}"));
        assert!((2..=NQ).contains(&md.n), "{kind:?}: n = {}", md.n);
        assert_eq!(
            defs::coordinates(kind).len(),
            md.n,
            "{kind:?}: one (position, velocity) pair per coordinate of q"
        );
    }
}

#[test]
fn every_coordinate_is_an_output_of_its_model() {
    for &kind in ModelKind::ALL {
        let coordinates = defs::coordinates(kind);
        assert_eq!(
            coordinates.get(THETA),
            Some(&(vr::THETA, vr::OMEGA)),
            "{kind:?}: coordinate {THETA} of q is θ"
        );
        assert_eq!(
            coordinates.get(X),
            Some(&(vr::X, vr::V)),
            "{kind:?}: coordinate {X} of q is x"
        );
        let mut seen = BTreeSet::new();
        for (i, &(pos, vel)) in coordinates.iter().enumerate() {
            for vref in [pos, vel] {
                let v = kind.variable(vref).unwrap_or_else(|| {
                    panic!("{kind:?}: coordinate {i}: value reference {vref} is not a variable of the model")
                });
                assert_eq!(v.ty, VarType::Real, "{kind:?}: {} must be a Real", v.name);
                assert_eq!(
                    v.causality,
                    Causality::Output,
                    "{kind:?}: {} must be an output",
                    v.name
                );
                assert_eq!(
                    v.variability,
                    Variability::Continuous,
                    "{kind:?}: {} must be continuous",
                    v.name
                );
                assert!(seen.insert(vref), "{kind:?}: {} twice", v.name);
            }
        }
    }
}
