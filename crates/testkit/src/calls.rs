//! Driving an instance through the C ABI into each state a master can reach, calling each
//! function there with harmless arguments, and telling which state an instance is in: what the
//! call-sequence matrix and the robustness tests share.

use std::ffi::{c_char, c_int};
use std::ptr;

use leadscrew_models::{vr, ModelKind};

use crate::ffi::{
    api, FmuState, Inst, DISCARD, DO_STEP_STATUS, ERROR, LAST_SUCCESSFUL_TIME, OK, PENDING_STATUS,
    TERMINATED,
};
use crate::fmi2::{Func, State};

/// The model the call sequences use: it has Real, Integer (a selector among them) and Boolean variables.
pub const MODEL: ModelKind = ModelKind::Backlash;

/// The states a master can reach (stepFailed through the work limit `max_steps`; stepInProgress,
/// stepCanceled and fatal never happen: `fmi2DoStep` is synchronous and internal failures are
/// fmi2Error).
pub const REACHABLE: [State; 6] = [
    State::Instantiated,
    State::InitializationMode,
    State::StepComplete,
    State::StepFailed,
    State::Terminated,
    State::Error,
];

/// The four functions of [`Inst::probe`], which change nothing when allowed and nothing when
/// forbidden.
pub const PROBES: [Func; 4] = [
    Func::GetReal,
    Func::SetReal,
    Func::GetRealStatus,
    Func::GetRealOutputDerivatives,
];

/// How the motor side of the instances of [`drive_in`] is driven: the default (speed), or the
/// torque drive, whose rotor is a state (the FMU state and its serialization carry it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotorSide {
    /// `drive` at its start value (speed)
    Default,
    /// `drive` = torque
    Torque,
}

/// Both ways, for a matrix that covers each.
pub const MOTOR_SIDES: [MotorSide; 2] = [MotorSide::Default, MotorSide::Torque];

/// What [`Inst::probe`] gives in `state` by the standard's table. It tells the reachable states
/// apart but for stepFailed and terminated, which differ only in `fmi2Terminate` (not harmless):
/// [`assert_state_named`] tells those apart.
pub fn expected_probe(state: State) -> [bool; 4] {
    PROBES.map(|f| f.allowed_in(state))
}

/// A new instance of [`MODEL`] driven into `state` by legal calls (error: straight from
/// instantiated, by a NaN parameter; stepFailed: a step cut short by `max_steps` = 1), its
/// probe checked and its log cleared; `None` for a state no call sequence reaches.
pub fn drive(state: State) -> Option<Inst> {
    drive_in(state, MotorSide::Default)
}

/// [`drive`], with the motor side driven as `side` says (set before anything else, so that every
/// state, error included, is reached in that drive).
pub fn drive_in(state: State, side: MotorSide) -> Option<Inst> {
    let a = api();
    let i = Inst::new(MODEL);
    // SAFETY: live instance, valid arguments.
    unsafe {
        if side == MotorSide::Torque {
            assert_eq!(
                i.set_integer(vr::DRIVE, leadscrew_models::table::drive::TORQUE),
                OK
            );
        }
        match state {
            State::Instantiated => {}
            State::Error => {
                assert_eq!(i.set_real(vr::R_M, f64::NAN), ERROR);
            }
            State::StepFailed => {
                assert_eq!(i.set_integer(vr::MAX_STEPS, 1), OK);
                i.init(&[(vr::OMEGA_IN, 2.0)]);
                assert_eq!(i.do_step(0.0, 1e-3), DISCARD, "{:?}", i.errors());
            }
            State::InitializationMode | State::StepComplete | State::Terminated => {
                assert_eq!((a.setup_experiment)(i.c, 0, 0.0, 0.0, 0, 0.0), OK);
                assert_eq!((a.enter_initialization_mode)(i.c), OK);
                if state != State::InitializationMode {
                    assert_eq!((a.exit_initialization_mode)(i.c), OK);
                }
                if state == State::Terminated {
                    assert_eq!((a.terminate)(i.c), OK);
                }
            }
            _ => return None,
        }
    }
    assert_eq!(i.probe(), expected_probe(state), "drive({state:?})");
    i.clear_log();
    Some(i)
}

/// Calls `func` on `i` with harmless, valid arguments; `None` for fmi2FreeInstance (void; the
/// instance is gone afterwards) and `Some(OK)` for the three functions without an instance.
// `snapshot` is a handle the FMU checks against its own list (see `Inst::serialize`).
#[allow(clippy::not_unsafe_ptr_arg_deref)]
pub fn call(i: &mut Inst, func: Func, snapshot: FmuState) -> Option<c_int> {
    let a = api();
    let c = i.c;
    let (theta, theta_in, r_m) = (vr::THETA, vr::THETA_IN, vr::R_M);
    let mut r = [0.0f64; 4];
    let mut n = [0 as c_int; 4];
    let mut s: [*const c_char; 4] = [ptr::null(); 4];
    let mut new_state: FmuState = ptr::null_mut();
    let mut size = 0usize;
    let mut buf = vec![0 as c_char; 1 << 16];
    // SAFETY: live instance; every array has the length given.
    let status = unsafe {
        match func {
            Func::GetTypesPlatform | Func::GetVersion | Func::Instantiate => return Some(OK),
            Func::SetDebugLogging => (a.set_debug_logging)(c, 1, 0, ptr::null()),
            Func::FreeInstance => {
                (a.free_instance)(c);
                i.c = ptr::null_mut();
                return None;
            }
            Func::SetupExperiment => (a.setup_experiment)(c, 1, 1e-6, 0.0, 1, 10.0),
            Func::EnterInitializationMode => (a.enter_initialization_mode)(c),
            Func::ExitInitializationMode => (a.exit_initialization_mode)(c),
            Func::Terminate => (a.terminate)(c),
            Func::Reset => (a.reset)(c),
            Func::GetReal => (a.get_real)(
                c,
                [theta, r_m, vr::THETA_MOTOR, vr::OMEGA_MOTOR].as_ptr(),
                4,
                r.as_mut_ptr(),
            ),
            Func::GetInteger => (a.get_integer)(c, [vr::MODE].as_ptr(), 1, n.as_mut_ptr()),
            Func::GetBoolean => (a.get_boolean)(c, [vr::IN_CONTACT].as_ptr(), 1, n.as_mut_ptr()),
            Func::GetString => (a.get_string)(c, ptr::null(), 0, s.as_mut_ptr()),
            Func::SetReal => (a.set_real)(
                c,
                [theta_in, vr::TAU_MOTOR].as_ptr(),
                2,
                [0.25, 0.01].as_ptr(),
            ),
            Func::SetInteger => (a.set_integer)(c, ptr::null(), 0, ptr::null()),
            Func::SetBoolean => (a.set_boolean)(c, ptr::null(), 0, ptr::null()),
            Func::SetString => (a.set_string)(c, ptr::null(), 0, ptr::null()),
            Func::GetFMUstate => (a.get_fmu_state)(c, &mut new_state),
            Func::SetFMUstate => (a.set_fmu_state)(c, snapshot),
            Func::FreeFMUstate => {
                let mut p = snapshot;
                (a.free_fmu_state)(c, &mut p)
            }
            Func::SerializedFMUstateSize => (a.serialized_fmu_state_size)(c, snapshot, &mut size),
            Func::SerializeFMUstate => {
                (a.serialize_fmu_state)(c, snapshot, buf.as_mut_ptr(), buf.len())
            }
            Func::DeSerializeFMUstate => {
                (a.deserialize_fmu_state)(c, buf.as_ptr(), 0, &mut new_state)
            }
            Func::GetDirectionalDerivative => (a.get_directional_derivative)(
                c,
                [theta].as_ptr(),
                1,
                [theta_in].as_ptr(),
                1,
                [1.0].as_ptr(),
                r.as_mut_ptr(),
            ),
            Func::SetRealInputDerivatives => (a.set_real_input_derivatives)(
                c,
                [theta_in, vr::TAU_MOTOR].as_ptr(),
                2,
                [1, 1].as_ptr(),
                [0.0, 0.5].as_ptr(),
            ),
            Func::GetRealOutputDerivatives => (a.get_real_output_derivatives)(
                c,
                [theta, vr::THETA_MOTOR, vr::OMEGA_MOTOR].as_ptr(),
                3,
                [1, 1, 1].as_ptr(),
                r.as_mut_ptr(),
            ),
            Func::DoStep => (a.do_step)(c, 0.0, 1e-3, 0),
            Func::CancelStep => (a.cancel_step)(c),
            Func::GetStatus => (a.get_status)(c, DO_STEP_STATUS, n.as_mut_ptr()),
            Func::GetRealStatus => (a.get_real_status)(c, LAST_SUCCESSFUL_TIME, r.as_mut_ptr()),
            Func::GetIntegerStatus => (a.get_integer_status)(c, DO_STEP_STATUS, n.as_mut_ptr()),
            Func::GetBooleanStatus => (a.get_boolean_status)(c, TERMINATED, n.as_mut_ptr()),
            Func::GetStringStatus => (a.get_string_status)(c, PENDING_STATUS, s.as_mut_ptr()),
        }
    };
    Some(status)
}

/// Asserts that the FMU says `i` is in `state`: `fmi2CancelStep`, forbidden in every reachable
/// state, must log "fmi2CancelStep: Illegal call sequence (state `<state>`)". The standard puts
/// an instance in error after that fmi2Error (this FMU keeps the state, see
/// [`crate::fmi2::Deviation::ForbiddenCallKeepsState`]), so make this the last check on an
/// instance, or reset it afterwards.
pub fn assert_state_named(i: &Inst, state: State, ctx: &str) {
    i.clear_log();
    // SAFETY: live instance.
    assert_eq!(unsafe { (api().cancel_step)(i.c) }, ERROR, "{ctx}");
    let want = format!(
        "fmi2CancelStep: Illegal call sequence (state {})",
        state.name()
    );
    assert!(
        i.errors().contains(&want),
        "{ctx}: the FMU is not in {}: {:?}",
        state.name(),
        i.errors()
    );
}

/// After `fmi2Reset` the instance is as new: it initializes and steps.
pub fn assert_recovers(i: &Inst, ctx: &str) {
    assert_eq!(i.reset(), OK, "fmi2Reset: {ctx}");
    assert_eq!(i.probe(), expected_probe(State::Instantiated), "{ctx}");
    i.init(&[(vr::OMEGA_IN, 2.0)]);
    assert_eq!(i.do_step(0.0, 1e-3), OK, "{ctx}: {:?}", i.errors());
    assert!(i.get_real(vr::THETA).is_finite());
}
