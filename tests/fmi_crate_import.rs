//! The packaged `LeadScrewBasic.fmu` imported with the `fmi` crate (an FMI 2.0 importer written
//! elsewhere): it unzips the FMU, parses our modelDescription.xml with its own schema, loads the
//! shared library and calls it through the C ABI. The run is checked against closed-form check 1
//! of docs/physics.md §9 (steady sliding torque, `leadscrew_testkit::oracle`).
//!
//! It checks the shipped file, `target/fmu/LeadScrewBasic.fmu` of the packaging step: without
//! it the test is skipped with a message, and `bash tests/run`, which packages first, makes it
//! required (`LEADSCREW_REQUIRE_PACKAGED`).

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::traits::FmiImport;
use leadscrew_models::ModelKind;
use leadscrew_testkit::oracle::Basic;
use leadscrew_testkit::paths::packaged_fmu_or_skip;

#[test]
fn basic_fmu_through_the_fmi_crate_reproduces_check_1() {
    let test = "basic_fmu_through_the_fmi_crate_reproduces_check_1";
    let Some(fmu) = packaged_fmu_or_skip(ModelKind::Basic, test) else {
        return;
    };
    let import: Fmi2Import = fmi::import::from_path(fmu).expect("the fmi crate reads the FMU");
    let md = import.model_description();
    let vr = |name: &str| {
        md.model_variables
            .variables
            .iter()
            .find(|v| v.name == name)
            .unwrap_or_else(|| panic!("variable {name} in the modelDescription"))
            .value_reference
    };
    let mut inst = import
        .instantiate_cs("check1", false, true)
        .expect("instantiate");
    let (omega, load, c) = (50.0, -50.0, 1e-3);
    inst.setup_experiment(Some(1e-10), 0.0, None)
        .expect("setup");
    inst.set_real(&[vr("omega_in"), vr("F_load"), vr("c")], &[omega, load, c])
        .expect("set");
    // the selector is an Integer: set like one (speed drive, 2, stated although the default)
    inst.set_integer(&[vr("drive")], &[2]).expect("set drive");
    inst.enter_initialization_mode().expect("enter init");
    inst.exit_initialization_mode().expect("exit init");
    let h = 1e-3;
    for i in 0..600 {
        inst.do_step(i as f64 * h, h, true).expect("step");
    }
    let mut out = [0.0; 2];
    inst.get_real(&[vr("tau_coupling"), vr("N")], &mut out)
        .expect("get");
    let (tau, n) = (out[0], out[1]);

    // check 1: k(θ_i − θ) = (c − r_m² tan λ ξ c_x) ω + r_m ξ (R − F0 s) + T0 s on N's flank
    let expected = Basic {
        c,
        ..Basic::defaults()
    }
    .steady_torque_on(omega, load, n.signum());
    assert!(
        ((tau - expected) / expected).abs() < 1e-6,
        "tau {tau} vs closed form {expected}"
    );
    assert!(n < 0.0, "a resisting load is carried by the negative flank");
}
