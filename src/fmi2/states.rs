//! The FMI 2.0 state machines as data: the states of an instance, the 44 functions and ONE
//! table saying in which states each function may be called (FMI 2.0.x, section 4.2.4,
//! "State Machine of Calling Sequence from Master to Slave" for Co-Simulation, section 3.2.3
//! for Model Exchange; the same masks as the Modelica Association's Reference FMUs). The two
//! interfaces share the states before and after the simulation (instantiated, initialization
//! mode, terminated, error); [`Func::only_for`] says which functions belong to one interface
//! only. Every exported function checks its row through [`Func::allowed_in`].
//!
//! The tests do not read this table: they check the FMU's answers against the standard's own
//! table, written out independently in `crates/testkit` (`leadscrew_testkit::fmi2`).

/// The state of one instance (the standard's states; `startAndEnd`, before `fmi2Instantiate` and
/// after `fmi2FreeInstance`, has no instance and so is not one of them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`
    InitializationMode,
    /// After `fmi2ExitInitializationMode` or a successful `fmi2DoStep`
    StepComplete,
    /// During an asynchronous `fmi2DoStep` (never happens here: `fmi2DoStep` is synchronous)
    StepInProgress,
    /// After `fmi2DoStep` returned `fmi2Discard`
    StepFailed,
    /// After `fmi2CancelStep` (never happens here)
    StepCanceled,
    /// After `fmi2Terminate`
    Terminated,
    /// After a call returned `fmi2Error`
    Error,
    /// After a call returned `fmi2Fatal` (never happens here: internal failures are `fmi2Error`)
    Fatal,
    /// Model Exchange: after `fmi2ExitInitializationMode` or `fmi2EnterEventMode`
    EventMode,
    /// Model Exchange: after `fmi2EnterContinuousTimeMode`
    ContinuousTimeMode,
}

impl State {
    /// Every state, in the order of the standard's table (for the tests).
    #[allow(dead_code)]
    pub(crate) const ALL: [State; 11] = [
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
        State::StepInProgress,
        State::StepFailed,
        State::StepCanceled,
        State::Terminated,
        State::Error,
        State::Fatal,
        State::EventMode,
        State::ContinuousTimeMode,
    ];

    /// The state's bit in a mask of [`STATE_TABLE`].
    pub(crate) const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// The state's name as the standard writes it (used in the log).
    pub(crate) const fn name(self) -> &'static str {
        match self {
            State::Instantiated => "instantiated",
            State::InitializationMode => "initializationMode",
            State::StepComplete => "stepComplete",
            State::StepInProgress => "stepInProgress",
            State::StepFailed => "stepFailed",
            State::StepCanceled => "stepCanceled",
            State::Terminated => "terminated",
            State::Error => "error",
            State::Fatal => "fatal",
            State::EventMode => "eventMode",
            State::ContinuousTimeMode => "continuousTimeMode",
        }
    }
}

/// The 34 functions of the FMI 2.0 Co-Simulation interface and the 10 of Model Exchange;
/// `Func::X as usize` is X's row in [`STATE_TABLE`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Func {
    GetTypesPlatform,
    GetVersion,
    SetDebugLogging,
    Instantiate,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetEventIndicators,
    GetContinuousStates,
    GetDerivatives,
    GetNominalsOfContinuousStates,
}

/// The interface an instance serves (`fmuType` of `fmi2Instantiate`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Interface {
    /// `fmi2CoSimulation`
    CoSimulation,
    /// `fmi2ModelExchange`
    ModelExchange,
}

/// One row of the state table.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rule {
    /// The function
    pub(crate) func: Func,
    /// Its C name
    pub(crate) name: &'static str,
    /// Bit `State::bit()` set: the function may be called in that state
    pub(crate) allowed: u16,
}

const I: u16 = State::Instantiated.bit();
const M: u16 = State::InitializationMode.bit();
const C: u16 = State::StepComplete.bit();
const P: u16 = State::StepInProgress.bit();
const F: u16 = State::StepFailed.bit();
const X: u16 = State::StepCanceled.bit();
const T: u16 = State::Terminated.bit();
const E: u16 = State::Error.bit();
const Z: u16 = State::Fatal.bit();
const V: u16 = State::EventMode.bit();
const K: u16 = State::ContinuousTimeMode.bit();

/// Every state with an instance that is not broken or running: where the instance can be freed,
/// reset, and its FMU state taken, restored or serialized.
const ANY_IDLE: u16 = I | M | C | F | X | T | E | V | K;
/// Where values can be read (in `error` for debugging only).
const READABLE: u16 = M | C | F | X | T | E | V | K;
/// Where Reals can be written (which ones: `Instance::set_*` decides by `Phase`).
const WRITABLE: u16 = I | M | C | V | K;
/// Where Integers, Booleans and Strings can be written: Model Exchange changes discrete
/// variables in event mode only.
const WRITABLE_DISCRETE: u16 = I | M | C | V;
/// Where the Model Exchange functions that read the model at the current state can be called.
const ME_READABLE: u16 = M | V | K | T | E;
/// Where the `fmi2Get*Status` functions can be called.
const STATUS: u16 = C | P | F | T;

/// The state machine: for each function (row `Func::X as usize`), the states in which it may be
/// called. A call in any other state returns `fmi2Error`, logs "Illegal call sequence" and
/// leaves the state as it was.
///
/// `fmi2Instantiate` has no instance to check (it is only allowed in `startAndEnd`), and
/// `fmi2GetTypesPlatform`/`fmi2GetVersion` take none: their rows are for completeness.
pub(crate) const STATE_TABLE: [Rule; 44] = [
    rule(
        Func::GetTypesPlatform,
        "fmi2GetTypesPlatform",
        ANY_IDLE | P | Z,
    ),
    rule(Func::GetVersion, "fmi2GetVersion", ANY_IDLE | P | Z),
    rule(Func::SetDebugLogging, "fmi2SetDebugLogging", ANY_IDLE | P),
    rule(Func::Instantiate, "fmi2Instantiate", 0),
    rule(Func::FreeInstance, "fmi2FreeInstance", ANY_IDLE),
    rule(Func::SetupExperiment, "fmi2SetupExperiment", I),
    rule(
        Func::EnterInitializationMode,
        "fmi2EnterInitializationMode",
        I,
    ),
    rule(
        Func::ExitInitializationMode,
        "fmi2ExitInitializationMode",
        M,
    ),
    rule(Func::Terminate, "fmi2Terminate", C | F | V | K),
    rule(Func::Reset, "fmi2Reset", ANY_IDLE),
    rule(Func::GetReal, "fmi2GetReal", READABLE),
    rule(Func::GetInteger, "fmi2GetInteger", READABLE),
    rule(Func::GetBoolean, "fmi2GetBoolean", READABLE),
    rule(Func::GetString, "fmi2GetString", READABLE),
    rule(Func::SetReal, "fmi2SetReal", WRITABLE),
    rule(Func::SetInteger, "fmi2SetInteger", WRITABLE_DISCRETE),
    rule(Func::SetBoolean, "fmi2SetBoolean", WRITABLE_DISCRETE),
    rule(Func::SetString, "fmi2SetString", WRITABLE_DISCRETE),
    rule(Func::GetFMUstate, "fmi2GetFMUstate", ANY_IDLE),
    rule(Func::SetFMUstate, "fmi2SetFMUstate", ANY_IDLE),
    rule(Func::FreeFMUstate, "fmi2FreeFMUstate", ANY_IDLE),
    rule(
        Func::SerializedFMUstateSize,
        "fmi2SerializedFMUstateSize",
        ANY_IDLE,
    ),
    rule(Func::SerializeFMUstate, "fmi2SerializeFMUstate", ANY_IDLE),
    rule(
        Func::DeSerializeFMUstate,
        "fmi2DeSerializeFMUstate",
        ANY_IDLE,
    ),
    rule(
        Func::GetDirectionalDerivative,
        "fmi2GetDirectionalDerivative",
        READABLE,
    ),
    rule(
        Func::SetRealInputDerivatives,
        "fmi2SetRealInputDerivatives",
        I | M | C,
    ),
    rule(
        Func::GetRealOutputDerivatives,
        "fmi2GetRealOutputDerivatives",
        C | F | X | T | E,
    ),
    rule(Func::DoStep, "fmi2DoStep", C),
    rule(Func::CancelStep, "fmi2CancelStep", P),
    rule(Func::GetStatus, "fmi2GetStatus", STATUS),
    rule(Func::GetRealStatus, "fmi2GetRealStatus", STATUS),
    rule(Func::GetIntegerStatus, "fmi2GetIntegerStatus", STATUS),
    rule(Func::GetBooleanStatus, "fmi2GetBooleanStatus", STATUS),
    rule(Func::GetStringStatus, "fmi2GetStringStatus", STATUS),
    rule(Func::EnterEventMode, "fmi2EnterEventMode", V | K),
    rule(Func::NewDiscreteStates, "fmi2NewDiscreteStates", V),
    rule(
        Func::EnterContinuousTimeMode,
        "fmi2EnterContinuousTimeMode",
        V,
    ),
    rule(
        Func::CompletedIntegratorStep,
        "fmi2CompletedIntegratorStep",
        K,
    ),
    rule(Func::SetTime, "fmi2SetTime", V | K),
    rule(Func::SetContinuousStates, "fmi2SetContinuousStates", K),
    rule(
        Func::GetEventIndicators,
        "fmi2GetEventIndicators",
        ME_READABLE,
    ),
    rule(
        Func::GetContinuousStates,
        "fmi2GetContinuousStates",
        ME_READABLE,
    ),
    rule(Func::GetDerivatives, "fmi2GetDerivatives", ME_READABLE),
    rule(
        Func::GetNominalsOfContinuousStates,
        "fmi2GetNominalsOfContinuousStates",
        I | V | K | T | E,
    ),
];

// Row `i` of the table is the function `i`: checked at compile time.
const _: () = {
    let mut i = 0;
    while i < STATE_TABLE.len() {
        assert!(
            STATE_TABLE[i].func as usize == i,
            "STATE_TABLE rows out of order"
        );
        i += 1;
    }
};

const fn rule(func: Func, name: &'static str, allowed: u16) -> Rule {
    Rule {
        func,
        name,
        allowed,
    }
}

impl Func {
    /// The function's row of [`STATE_TABLE`].
    pub(crate) const fn rule(self) -> &'static Rule {
        &STATE_TABLE[self as usize]
    }

    /// The function's C name.
    pub(crate) const fn name(self) -> &'static str {
        self.rule().name
    }

    /// The interface the function belongs to, if only one: called on an instance of the other,
    /// it is an illegal call whatever the state.
    pub(crate) const fn only_for(self) -> Option<Interface> {
        match self {
            Func::SetRealInputDerivatives
            | Func::GetRealOutputDerivatives
            | Func::DoStep
            | Func::CancelStep
            | Func::GetStatus
            | Func::GetRealStatus
            | Func::GetIntegerStatus
            | Func::GetBooleanStatus
            | Func::GetStringStatus => Some(Interface::CoSimulation),
            Func::EnterEventMode
            | Func::NewDiscreteStates
            | Func::EnterContinuousTimeMode
            | Func::CompletedIntegratorStep
            | Func::SetTime
            | Func::SetContinuousStates
            | Func::GetEventIndicators
            | Func::GetContinuousStates
            | Func::GetDerivatives
            | Func::GetNominalsOfContinuousStates => Some(Interface::ModelExchange),
            _ => None,
        }
    }

    /// Whether the function may be called in `state`: THE check of the state machine.
    pub(crate) const fn allowed_in(self, state: State) -> bool {
        self.rule().allowed & state.bit() != 0
    }
}
