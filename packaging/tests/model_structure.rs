//! The `<ModelStructure>` that `render` declares, against what the FMU does:
//!
//! - `Outputs` with `dependencies=""` (no direct feedthrough): setting any input between two
//!   `fmi2DoStep` calls leaves every output as it is;
//! - `InitialUnknowns` with their `dependencies`: a known of Initialization Mode (FMI 2.0,
//!   2.2.8: the inputs and the variables with initial `exact`) that is not declared must not
//!   move any initial unknown when it changes, and the declared ones include those that do.

use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::table::{Causality, Initial, Start, VarDef, VarType};
use leadscrew_models::ModelKind;
use packaging::model_description::{
    effective_initial, initial_unknown_dependencies, initial_unknown_indices, model_variables,
    render,
};

/// Every output value of the instance, as bits (Reals) or numbers.
fn outputs(inst: &Instance, vars: &[&VarDef], which: &[usize]) -> Vec<(String, u64)> {
    which
        .iter()
        .map(|&k| {
            let v = vars[k - 1];
            let bits = match v.ty {
                VarType::Real => inst.get_real(v.vr).map(f64::to_bits),
                VarType::Integer => inst.get_integer(v.vr).map(|x| x as u64),
                VarType::Boolean => inst.get_boolean(v.vr).map(u64::from),
            }
            .unwrap_or_else(|e| panic!("{}: {e:?}", v.name));
            (v.name.to_string(), bits)
        })
        .collect()
}

#[test]
fn outputs_have_no_direct_feedthrough() {
    for &kind in ModelKind::ALL {
        assert!(render(kind).contains("dependencies=\"\""), "{kind:?}");
        let vars = model_variables(kind);
        let out: Vec<usize> = (1..=vars.len())
            .filter(|&k| vars[k - 1].causality == Causality::Output)
            .collect();
        let mut inst = Instance::new(kind);
        inst.enter_initialization().expect("enter");
        inst.exit_initialization().expect("exit");
        for k in 0..20 {
            inst.do_step(k as f64 * 1e-4, 1e-4).expect("step");
        }
        let before = outputs(&inst, &vars, &out);
        for v in vars.iter().filter(|v| v.causality == Causality::Input) {
            inst.set_real(v.vr, 7.5, Phase::Stepping)
                .expect("set input");
            assert_eq!(
                outputs(&inst, &vars, &out),
                before,
                "{kind:?}: setting {} changed an output before fmi2DoStep",
                v.name
            );
        }
        // and the next step does see them
        inst.do_step(20.0 * 1e-4, 1e-4).expect("step");
        assert_ne!(outputs(&inst, &vars, &out), before, "{kind:?}");
    }
}

/// A known of Initialization Mode: an input or a variable with initial exact.
fn is_known(v: &VarDef) -> bool {
    v.causality == Causality::Input
        || (v.causality != Causality::Independent && effective_initial(v) == Some(Initial::Exact))
}

/// The value changed a little, still valid: Reals by 1 % (or 1e-3 from zero), Integers to
/// another valid value, Booleans negated.
fn perturbed(v: &VarDef, inst: &mut Instance) {
    match v.ty {
        VarType::Real => {
            let x = inst.get_real(v.vr).expect("real");
            let y = if x == 0.0 { 1e-3 } else { x * 1.01 };
            inst.set_real(v.vr, y, Phase::Initialization).expect("set");
        }
        VarType::Integer => {
            let x = inst.get_integer(v.vr).expect("integer");
            let y = match (v.min, v.max) {
                (_, Some(Start::Integer(hi))) if i64::from(x) < hi => x + 1,
                (Some(Start::Integer(lo)), _) if i64::from(x) > lo => x - 1,
                _ => x + 1,
            };
            inst.set_integer(v.vr, y, Phase::Initialization)
                .expect("set");
        }
        VarType::Boolean => {
            let x = inst.get_boolean(v.vr).expect("boolean");
            inst.set_boolean(v.vr, !x, Phase::Initialization)
                .expect("set");
        }
    }
}

#[test]
fn initial_unknowns_depend_on_the_declared_knowns_only() {
    for &kind in ModelKind::ALL {
        let vars = model_variables(kind);
        let unknowns = initial_unknown_indices(kind);
        let declared = initial_unknown_dependencies(kind);
        let fresh = || {
            let mut inst = Instance::new(kind);
            inst.enter_initialization().expect("enter");
            inst
        };
        let base = outputs(&fresh(), &vars, &unknowns);
        let mut moved_by_declared = 0;
        for k in 1..=vars.len() {
            let v = vars[k - 1];
            if !is_known(v) {
                assert!(!declared.contains(&k), "{kind:?}: {} is no known", v.name);
                continue;
            }
            let mut inst = fresh();
            perturbed(v, &mut inst);
            let moved = outputs(&inst, &vars, &unknowns) != base;
            if declared.contains(&k) {
                moved_by_declared += usize::from(moved);
            } else {
                assert!(
                    !moved,
                    "{kind:?}: {} moves an initial unknown but is not declared",
                    v.name
                );
            }
        }
        // F_load, theta_in and most parameters move N, tau_coupling, E_stored, ...
        assert!(moved_by_declared >= 5, "{kind:?}: {moved_by_declared}");
    }
}
