//! The FMI 3.0 state machines as data: the states of an instance, the 75 functions of
//! `fmi3Functions.h` and ONE table saying in which states each function may be called (FMI
//! 3.0.2, §2.3 "State Machine and Semantics" for the common states, §3.2 for Model Exchange,
//! §4.2 for Co-Simulation). Co-Simulation and Model Exchange share the states before and after
//! the simulation (instantiated, initialization mode, event mode, terminated);
//! [`Func::only_for`] says which functions belong to one interface only. Every exported function
//! checks its row through [`Func::allowed_in`].
//!
//! Where the text leaves a reading open, the table takes this one:
//!
//! - **Intermediate update mode** allows what §4.2 lists for it, and nothing else: getting the
//!   intermediate variables, their output derivatives, and setting the intermediate inputs
//!   (which variables, and when: the component decides by the flags of the callback and the
//!   importer's `requiredIntermediateVariables`). The functions of the super state FMU State
//!   Settable (reset, free, the FMU state functions, debug logging) are refused there: the
//!   instance is inside its own `fmi3DoStep` and cannot be reset, freed or restored from there.
//! - **Errors.** A call that returns `fmi3Error` puts the instance into terminated (§2.3, FMU
//!   State Settable), where it can be read, reset, freed or restored from an FMU state. A call
//!   the table forbids is refused with `fmi3Error` and changes nothing, as in FMI 2.0 here.
//! - `fmi3Terminate` from event mode, step mode and continuous-time mode (the states of the
//!   super state Initialized but terminated itself).
//! - The configuration modes, the clock and Scheduled Execution functions have their rows, but
//!   the models have no structural parameters and no clocks: the functions answer `fmi3Error`,
//!   and the configuration modes are never entered.
//!
//! The tests do not read this table: the call matrix of `src/fmi3/tests.rs` checks the FMU's
//! answers in every state a master can reach against the standard's rules written out there.

/// The state of one FMI 3.0 instance (before `fmi3Instantiate*` and after `fmi3FreeInstance`
/// there is no instance, so no state).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum State {
    /// After `fmi3Instantiate*` or `fmi3Reset`
    Instantiated,
    /// Between `fmi3EnterInitializationMode` and `fmi3ExitInitializationMode`
    InitializationMode,
    /// Model Exchange after `fmi3ExitInitializationMode` and `fmi3EnterEventMode`;
    /// Co-Simulation with event mode after those and after an event the step returned at
    EventMode,
    /// Co-Simulation: between steps
    StepMode,
    /// Co-Simulation: inside the importer's intermediate-update callback, called from
    /// `fmi3DoStep`
    IntermediateUpdateMode,
    /// Model Exchange: after `fmi3EnterContinuousTimeMode`
    ContinuousTimeMode,
    /// Never entered (no structural parameters)
    ConfigurationMode,
    /// Never entered (no tunable structural parameters)
    ReconfigurationMode,
    /// After `fmi3Terminate`, or a call that returned `fmi3Error`
    Terminated,
}

impl State {
    /// Every state (for the tests).
    #[allow(dead_code)]
    pub(crate) const ALL: [State; 9] = [
        State::Instantiated,
        State::InitializationMode,
        State::EventMode,
        State::StepMode,
        State::IntermediateUpdateMode,
        State::ContinuousTimeMode,
        State::ConfigurationMode,
        State::ReconfigurationMode,
        State::Terminated,
    ];

    /// The state's bit in a mask of [`STATE_TABLE`].
    pub(crate) const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// The state's name as the standard writes it (used in the log).
    pub(crate) const fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "Initialization Mode",
            State::EventMode => "Event Mode",
            State::StepMode => "Step Mode",
            State::IntermediateUpdateMode => "Intermediate Update Mode",
            State::ContinuousTimeMode => "Continuous-Time Mode",
            State::ConfigurationMode => "Configuration Mode",
            State::ReconfigurationMode => "Reconfiguration Mode",
            State::Terminated => "Terminated",
        }
    }
}

/// The 75 functions of `fmi3Functions.h`, in its order; `Func::X as usize` is X's row in
/// [`STATE_TABLE`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Func {
    GetVersion,
    SetDebugLogging,
    InstantiateModelExchange,
    InstantiateCoSimulation,
    InstantiateScheduledExecution,
    FreeInstance,
    EnterInitializationMode,
    ExitInitializationMode,
    EnterEventMode,
    Terminate,
    Reset,
    GetFloat32,
    GetFloat64,
    GetInt8,
    GetUInt8,
    GetInt16,
    GetUInt16,
    GetInt32,
    GetUInt32,
    GetInt64,
    GetUInt64,
    GetBoolean,
    GetString,
    GetBinary,
    GetClock,
    SetFloat32,
    SetFloat64,
    SetInt8,
    SetUInt8,
    SetInt16,
    SetUInt16,
    SetInt32,
    SetUInt32,
    SetInt64,
    SetUInt64,
    SetBoolean,
    SetString,
    SetBinary,
    SetClock,
    GetNumberOfVariableDependencies,
    GetVariableDependencies,
    GetFMUState,
    SetFMUState,
    FreeFMUState,
    SerializedFMUStateSize,
    SerializeFMUState,
    DeserializeFMUState,
    GetDirectionalDerivative,
    GetAdjointDerivative,
    EnterConfigurationMode,
    ExitConfigurationMode,
    GetIntervalDecimal,
    GetIntervalFraction,
    GetShiftDecimal,
    GetShiftFraction,
    SetIntervalDecimal,
    SetIntervalFraction,
    SetShiftDecimal,
    SetShiftFraction,
    EvaluateDiscreteStates,
    UpdateDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetContinuousStateDerivatives,
    GetEventIndicators,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    GetNumberOfEventIndicators,
    GetNumberOfContinuousStates,
    EnterStepMode,
    GetOutputDerivatives,
    DoStep,
    ActivateModelPartition,
}

/// The interface an instance serves (which `fmi3Instantiate*` made it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) enum Interface {
    /// `fmi3InstantiateCoSimulation`
    CoSimulation,
    /// `fmi3InstantiateModelExchange`
    ModelExchange,
    /// `fmi3InstantiateScheduledExecution` (never: it returns NULL)
    ScheduledExecution,
}

impl Interface {
    /// The interface's name as the standard writes it.
    pub(crate) const fn name(self) -> &'static str {
        match self {
            Interface::CoSimulation => "Co-Simulation",
            Interface::ModelExchange => "Model Exchange",
            Interface::ScheduledExecution => "Scheduled Execution",
        }
    }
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
const V: u16 = State::EventMode.bit();
const S: u16 = State::StepMode.bit();
const U: u16 = State::IntermediateUpdateMode.bit();
const K: u16 = State::ContinuousTimeMode.bit();
const C: u16 = State::ConfigurationMode.bit();
const R: u16 = State::ReconfigurationMode.bit();
const T: u16 = State::Terminated.bit();

/// The super state FMU State Settable: every state of an instance but intermediate update mode
/// (module doc).
const SETTABLE: u16 = I | M | V | S | K | C | R | T;
/// Where variables can be read (§2.3: instantiated gives the start values; terminated the
/// final values; intermediate update mode the intermediate variables).
const READABLE: u16 = I | M | V | S | U | K | T;
/// Where continuous-time variables (the float types) can be set (which ones: `Instance::set_*`
/// decides by the phase; intermediate update mode: the intermediate inputs only).
const WRITABLE_CONTINUOUS: u16 = I | M | V | S | U | K;
/// Where discrete variables (every other type) can be set: not in continuous-time mode (§3.2:
/// continuous inputs only) nor in intermediate update mode (§4.2: discrete inputs must not be
/// set).
const WRITABLE_DISCRETE: u16 = I | M | V | S;
/// Where the partial derivatives may be asked for.
const DERIVATIVES: u16 = M | V | S | K | T;
/// Where the Model Exchange functions that evaluate the model at the current state can be
/// called (§2.3 initialization mode, event mode, terminated; §3.2 continuous-time mode).
const ME_EVALUATE: u16 = M | V | K | T;
/// Where the clock functions of initialization and event mode can be called.
const CLOCKS: u16 = M | V;

/// The state machine: for each function (row `Func::X as usize`), the states in which it may be
/// called. A call in any other state returns `fmi3Error`, logs "Illegal call sequence" and
/// leaves the state as it was.
///
/// `fmi3Instantiate*` has no instance to check, and `fmi3GetVersion` takes none: their rows
/// are for completeness.
pub(crate) const STATE_TABLE: [Rule; 75] = [
    rule(Func::GetVersion, "fmi3GetVersion", SETTABLE | U),
    rule(Func::SetDebugLogging, "fmi3SetDebugLogging", SETTABLE),
    rule(
        Func::InstantiateModelExchange,
        "fmi3InstantiateModelExchange",
        0,
    ),
    rule(
        Func::InstantiateCoSimulation,
        "fmi3InstantiateCoSimulation",
        0,
    ),
    rule(
        Func::InstantiateScheduledExecution,
        "fmi3InstantiateScheduledExecution",
        0,
    ),
    rule(Func::FreeInstance, "fmi3FreeInstance", SETTABLE),
    rule(
        Func::EnterInitializationMode,
        "fmi3EnterInitializationMode",
        I,
    ),
    rule(
        Func::ExitInitializationMode,
        "fmi3ExitInitializationMode",
        M,
    ),
    rule(Func::EnterEventMode, "fmi3EnterEventMode", S | K),
    rule(Func::Terminate, "fmi3Terminate", V | S | K),
    rule(Func::Reset, "fmi3Reset", SETTABLE),
    rule(Func::GetFloat32, "fmi3GetFloat32", READABLE),
    rule(Func::GetFloat64, "fmi3GetFloat64", READABLE),
    rule(Func::GetInt8, "fmi3GetInt8", READABLE),
    rule(Func::GetUInt8, "fmi3GetUInt8", READABLE),
    rule(Func::GetInt16, "fmi3GetInt16", READABLE),
    rule(Func::GetUInt16, "fmi3GetUInt16", READABLE),
    rule(Func::GetInt32, "fmi3GetInt32", READABLE),
    rule(Func::GetUInt32, "fmi3GetUInt32", READABLE),
    rule(Func::GetInt64, "fmi3GetInt64", READABLE),
    rule(Func::GetUInt64, "fmi3GetUInt64", READABLE),
    rule(Func::GetBoolean, "fmi3GetBoolean", READABLE),
    rule(Func::GetString, "fmi3GetString", READABLE),
    rule(Func::GetBinary, "fmi3GetBinary", READABLE),
    rule(Func::GetClock, "fmi3GetClock", V),
    rule(Func::SetFloat32, "fmi3SetFloat32", WRITABLE_CONTINUOUS),
    rule(Func::SetFloat64, "fmi3SetFloat64", WRITABLE_CONTINUOUS),
    rule(Func::SetInt8, "fmi3SetInt8", WRITABLE_DISCRETE),
    rule(Func::SetUInt8, "fmi3SetUInt8", WRITABLE_DISCRETE),
    rule(Func::SetInt16, "fmi3SetInt16", WRITABLE_DISCRETE),
    rule(Func::SetUInt16, "fmi3SetUInt16", WRITABLE_DISCRETE),
    rule(Func::SetInt32, "fmi3SetInt32", WRITABLE_DISCRETE),
    rule(Func::SetUInt32, "fmi3SetUInt32", WRITABLE_DISCRETE),
    rule(Func::SetInt64, "fmi3SetInt64", WRITABLE_DISCRETE),
    rule(Func::SetUInt64, "fmi3SetUInt64", WRITABLE_DISCRETE),
    rule(Func::SetBoolean, "fmi3SetBoolean", WRITABLE_DISCRETE),
    rule(Func::SetString, "fmi3SetString", WRITABLE_DISCRETE),
    rule(Func::SetBinary, "fmi3SetBinary", WRITABLE_DISCRETE),
    rule(Func::SetClock, "fmi3SetClock", V),
    rule(
        Func::GetNumberOfVariableDependencies,
        "fmi3GetNumberOfVariableDependencies",
        SETTABLE,
    ),
    rule(
        Func::GetVariableDependencies,
        "fmi3GetVariableDependencies",
        SETTABLE,
    ),
    rule(Func::GetFMUState, "fmi3GetFMUState", SETTABLE),
    rule(Func::SetFMUState, "fmi3SetFMUState", SETTABLE),
    rule(Func::FreeFMUState, "fmi3FreeFMUState", SETTABLE),
    rule(
        Func::SerializedFMUStateSize,
        "fmi3SerializedFMUStateSize",
        SETTABLE,
    ),
    rule(Func::SerializeFMUState, "fmi3SerializeFMUState", SETTABLE),
    rule(
        Func::DeserializeFMUState,
        "fmi3DeserializeFMUState",
        SETTABLE,
    ),
    rule(
        Func::GetDirectionalDerivative,
        "fmi3GetDirectionalDerivative",
        DERIVATIVES,
    ),
    rule(
        Func::GetAdjointDerivative,
        "fmi3GetAdjointDerivative",
        DERIVATIVES,
    ),
    rule(
        Func::EnterConfigurationMode,
        "fmi3EnterConfigurationMode",
        I | V | S,
    ),
    rule(
        Func::ExitConfigurationMode,
        "fmi3ExitConfigurationMode",
        C | R,
    ),
    rule(Func::GetIntervalDecimal, "fmi3GetIntervalDecimal", CLOCKS),
    rule(Func::GetIntervalFraction, "fmi3GetIntervalFraction", CLOCKS),
    rule(Func::GetShiftDecimal, "fmi3GetShiftDecimal", CLOCKS),
    rule(Func::GetShiftFraction, "fmi3GetShiftFraction", CLOCKS),
    rule(Func::SetIntervalDecimal, "fmi3SetIntervalDecimal", CLOCKS),
    rule(Func::SetIntervalFraction, "fmi3SetIntervalFraction", CLOCKS),
    rule(Func::SetShiftDecimal, "fmi3SetShiftDecimal", CLOCKS),
    rule(Func::SetShiftFraction, "fmi3SetShiftFraction", CLOCKS),
    rule(
        Func::EvaluateDiscreteStates,
        "fmi3EvaluateDiscreteStates",
        V,
    ),
    rule(Func::UpdateDiscreteStates, "fmi3UpdateDiscreteStates", V),
    rule(
        Func::EnterContinuousTimeMode,
        "fmi3EnterContinuousTimeMode",
        V,
    ),
    rule(
        Func::CompletedIntegratorStep,
        "fmi3CompletedIntegratorStep",
        K,
    ),
    rule(Func::SetTime, "fmi3SetTime", V | K),
    rule(Func::SetContinuousStates, "fmi3SetContinuousStates", K),
    rule(
        Func::GetContinuousStateDerivatives,
        "fmi3GetContinuousStateDerivatives",
        ME_EVALUATE,
    ),
    rule(
        Func::GetEventIndicators,
        "fmi3GetEventIndicators",
        ME_EVALUATE,
    ),
    rule(
        Func::GetContinuousStates,
        "fmi3GetContinuousStates",
        ME_EVALUATE,
    ),
    rule(
        Func::GetNominalsOfContinuousStates,
        "fmi3GetNominalsOfContinuousStates",
        ME_EVALUATE,
    ),
    rule(
        Func::GetNumberOfEventIndicators,
        "fmi3GetNumberOfEventIndicators",
        SETTABLE,
    ),
    rule(
        Func::GetNumberOfContinuousStates,
        "fmi3GetNumberOfContinuousStates",
        SETTABLE,
    ),
    rule(Func::EnterStepMode, "fmi3EnterStepMode", V),
    rule(
        Func::GetOutputDerivatives,
        "fmi3GetOutputDerivatives",
        S | U | T,
    ),
    rule(Func::DoStep, "fmi3DoStep", S),
    rule(
        Func::ActivateModelPartition,
        "fmi3ActivateModelPartition",
        0,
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

    /// The interface the function belongs to, if only one: called on an instance of another,
    /// it is an illegal call whatever the state.
    pub(crate) const fn only_for(self) -> Option<Interface> {
        match self {
            Func::EnterStepMode | Func::GetOutputDerivatives | Func::DoStep => {
                Some(Interface::CoSimulation)
            }
            Func::EnterContinuousTimeMode
            | Func::CompletedIntegratorStep
            | Func::SetTime
            | Func::SetContinuousStates
            | Func::GetContinuousStateDerivatives
            | Func::GetEventIndicators
            | Func::GetContinuousStates
            | Func::GetNominalsOfContinuousStates
            | Func::GetNumberOfEventIndicators
            | Func::GetNumberOfContinuousStates => Some(Interface::ModelExchange),
            Func::ActivateModelPartition => Some(Interface::ScheduledExecution),
            _ => None,
        }
    }

    /// Whether the function may be called in `state`: THE check of the state machine.
    pub(crate) const fn allowed_in(self, state: State) -> bool {
        self.rule().allowed & state.bit() != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_state_has_a_bit_of_its_own() {
        let mut seen = 0u16;
        for s in State::ALL {
            assert_eq!(seen & s.bit(), 0);
            seen |= s.bit();
        }
    }
}
