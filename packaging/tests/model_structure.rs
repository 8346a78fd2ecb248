//! The `<ModelStructure>` that `render` declares, against what the FMU does:
//!
//! - `Outputs` with their `dependencies` on the continuous states and the inputs (one
//!   declaration for both interfaces): in Model Exchange an output that moves when an input
//!   moves at the same instant declares that input, and every input an output declares moves
//!   it in some model, drive and mode; in Co-Simulation setting an input between two
//!   `fmi2DoStep` calls leaves every output as it is (the declared inputs are a dependency a
//!   master may assume without one being there);
//! - `InitialUnknowns` with their `dependencies`: a known of Initialization Mode (FMI 2.0,
//!   2.2.8: the inputs and the variables with initial `exact`) that is not declared must not
//!   move any initial unknown when it changes, and the declared ones include those that do.

use leadscrew_fmu::instance::{Instance, Phase};
use leadscrew_models::table::drive;
use leadscrew_models::table::{Causality, Initial, Start, VarDef, VarType};
use leadscrew_models::vr;
use leadscrew_models::ModelKind;
use packaging::model_description::{
    effective_initial, initial_unknown_dependencies, initial_unknown_indices, model_variables,
    output_dependencies, state_indices,
};
use std::collections::BTreeSet;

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
fn co_simulation_outputs_belong_to_the_last_communication_point() {
    for &kind in ModelKind::ALL {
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

/// A Model Exchange instance of `kind` in continuous-time mode, with the drive, a hand and a
/// start speed of the screw (0: at rest, stuck; 2 rad/s: slipping).
fn model_exchange(kind: ModelKind, drv: i32, lead: f64, omega: f64) -> Instance {
    let mut inst = Instance::new_model_exchange(kind);
    inst.setup_experiment(None, 0.0, None).expect("setup");
    inst.set_integer(vr::DRIVE, drv, Phase::Instantiated)
        .expect("drive");
    for (v, x) in [
        (vr::LEAD, lead),
        (vr::OMEGA, omega),
        (vr::OMEGA_IN, 2.0),
        (vr::F_LOAD, -50.0),
        (vr::TAU_MOTOR, 0.1),
    ] {
        inst.set_real(v, x, Phase::Instantiated).expect("set");
    }
    inst.enter_initialization().expect("enter");
    inst.exit_initialization().expect("exit");
    inst.me_new_discrete_states().expect("event iteration");
    inst
}

/// The Real outputs of a Model Exchange instance at its current instant.
fn me_reals(inst: &mut Instance, vars: &[&VarDef], which: &[usize]) -> Vec<u64> {
    inst.refresh_outputs().expect("outputs");
    which
        .iter()
        .map(|&k| {
            inst.get_real(vars[k - 1].vr)
                .map(f64::to_bits)
                .expect("real")
        })
        .collect()
}

/// The declared dependencies of the outputs are true in Model Exchange (FMI 2.0.5 §2.2.8, the
/// knowns of Continuous-Time Mode: inputs and continuous states): every model, the three drives,
/// either hand, at rest and slipping; an input changed at the same instant moves only outputs
/// that declare it, and every output declares every continuous state. Conversely each input an
/// output declares moves it in at least one of these cases (the declaration is not a blanket
/// one: a Co-Simulation master that orders its calls by it sees no loop that is not there).
#[test]
fn model_exchange_outputs_depend_on_the_declared_inputs() {
    let mut seen: BTreeSet<(&str, &str)> = BTreeSet::new();
    let mut declared_all: BTreeSet<(&str, &str)> = BTreeSet::new();
    for &kind in ModelKind::ALL {
        let vars = model_variables(kind);
        let reals: Vec<usize> = (1..=vars.len())
            .filter(|&k| {
                vars[k - 1].causality == Causality::Output && vars[k - 1].ty == VarType::Real
            })
            .collect();
        let states: BTreeSet<usize> = state_indices(kind).into_iter().map(|(s, _)| s).collect();
        for &k in &reals {
            let deps: BTreeSet<usize> =
                output_dependencies(kind, vars[k - 1]).into_iter().collect();
            assert!(
                states.is_subset(&deps),
                "{kind:?}: {} omits a state",
                vars[k - 1].name
            );
            for &d in deps.difference(&states) {
                declared_all.insert((vars[k - 1].name, vars[d - 1].name));
            }
        }
        for drv in [drive::ANGLE, drive::SPEED, drive::TORQUE] {
            for lead in [0.002, -0.002] {
                for omega in [0.0, 2.0] {
                    let mut inst = model_exchange(kind, drv, lead, omega);
                    let before = me_reals(&mut inst, &vars, &reals);
                    for input in vars.iter().filter(|v| v.causality == Causality::Input) {
                        let mut probe = inst.clone();
                        let x = probe.get_real(input.vr).expect("input");
                        probe
                            .set_real(input.vr, x + 0.25 * (1.0 + x.abs()), Phase::Stepping)
                            .expect("set input");
                        let after = me_reals(&mut probe, &vars, &reals);
                        for (j, &k) in reals.iter().enumerate() {
                            if after[j] == before[j] {
                                continue;
                            }
                            let out = vars[k - 1];
                            let idx = vars.iter().position(|v| v.vr == input.vr).map(|i| i + 1);
                            let deps = output_dependencies(kind, out);
                            assert!(
                                idx.is_some_and(|i| deps.contains(&i)),
                                "{kind:?} drive {drv} lead {lead} omega {omega}: {} moves with {} but does not declare it",
                                out.name,
                                input.name
                            );
                            seen.insert((out.name, input.name));
                        }
                    }
                }
            }
        }
    }
    let unseen: Vec<_> = declared_all.difference(&seen).collect();
    assert!(unseen.is_empty(), "declared, never observed: {unseen:?}");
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
