//! The call sequences of FMI 2.0 for Co-Simulation as the standard states them, written here
//! independently of the FMU's own table (`src/fmi2/states.rs`), so that the tests check the FMU
//! against the standard and not against itself.
//!
//! The source is FMI 2.0.5, section 4.2.4 "State Machine of Calling Sequence from Master to
//! Slave": its table of the functions allowed in each state ([`TABLE`], cell by cell) and its
//! Figure 11, the state machine, for the state after a call ([`after`]):
//!
//! - `fmi2DoStep` returning `fmi2OK` (or `fmi2Warning`) stays in stepComplete, `fmi2Discard` goes
//!   to stepFailed, `fmi2Pending` to stepInProgress; `fmi2CancelStep` goes to stepCanceled;
//! - `fmi2Terminate` goes from stepComplete or stepFailed to terminated; `fmi2Reset` from every
//!   state of slaveSetableFMUstate to instantiated;
//! - `fmi2SetFMUstate` "transitions to the given state": to the state in which the FMU state was
//!   recorded (§2.1.8: the FMU state includes "FMU internal status information"). This is also how a master
//!   redoes a discarded step (§4.2.2, `fmi2DoStep`, `fmi2Discard`: "Redoing a step
//!   is performed by calling `fmi2SetFMUState` and afterwards calling `fmi2DoStep`"): the state
//!   recorded at the start of the failed step is stepComplete, where `fmi2DoStep` is allowed;
//! - a call that returns `fmi2Error` goes to error, `fmi2Fatal` to fatal. (Figure 11 draws the
//!   error transition from slaveUnderEvaluation, which does not contain terminated; §2.1.3 says
//!   of `fmi2Error` without exception that the simulation cannot be continued with the instance,
//!   so [`after`] goes to error from terminated too.)
//! - `fmi2Discard` of any other function (a status the FMU cannot provide, §4.2.3) changes no
//!   state.
//!
//! The standard does not say what an FMU does with a call its table forbids (the master must not
//! make it). This FMU returns `fmi2Error`, after which Figure 11 is in error.
//!
//! Where this FMU departs from the standard, [`DEVIATIONS`] lists it, and [`expected_after`] /
//! [`expected_after_forbidden`] say what the FMU does instead: the tests expect that, so that
//! they pass and still fail on any other difference. Removing an entry from [`DEVIATIONS`] makes
//! the tests expect the standard there.

use std::ffi::c_int;

use crate::ffi::{DISCARD, ERROR, FATAL, OK, PENDING, WARNING};

/// A state of the standard's table (startAndEnd: before `fmi2Instantiate`, after
/// `fmi2FreeInstance`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum State {
    StartAndEnd,
    Instantiated,
    InitializationMode,
    StepComplete,
    StepInProgress,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
    Fatal,
}

impl State {
    /// The columns of the standard's table, in its order.
    pub const ALL: [State; 10] = [
        State::StartAndEnd,
        State::Instantiated,
        State::InitializationMode,
        State::StepComplete,
        State::StepInProgress,
        State::StepFailed,
        State::StepCanceled,
        State::Terminated,
        State::Error,
        State::Fatal,
    ];

    /// The state's name as the standard writes it (and the FMU logs it).
    pub const fn name(self) -> &'static str {
        match self {
            State::StartAndEnd => "startAndEnd",
            State::Instantiated => "instantiated",
            State::InitializationMode => "initializationMode",
            State::StepComplete => "stepComplete",
            State::StepInProgress => "stepInProgress",
            State::StepFailed => "stepFailed",
            State::StepCanceled => "stepCanceled",
            State::Terminated => "terminated",
            State::Error => "error",
            State::Fatal => "fatal",
        }
    }

    /// The state of this name.
    pub fn from_name(name: &str) -> Option<State> {
        State::ALL.into_iter().find(|s| s.name() == name)
    }

    /// Whether an instance in this state has left initialization mode since it was instantiated
    /// or reset (the FMU's own notion, which [`Deviation::SetFmuStateByInitialization`] needs);
    /// `None` for error, where it depends on the way there.
    pub const fn initialized(self) -> Option<bool> {
        match self {
            State::StartAndEnd | State::Instantiated | State::InitializationMode => Some(false),
            State::Error | State::Fatal => None,
            _ => Some(true),
        }
    }
}

/// The 34 functions of FMI 2.0 for Co-Simulation, in the order of the standard's table (which is
/// also the opcode order of the fuzz target's programs: its committed seeds depend on it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Func {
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
}

/// A cell of the standard's table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cell {
    /// Not allowed (empty)
    No,
    /// Allowed ("x")
    Yes,
    /// Allowed under the standard's numbered condition: 1, 3, 6 say which variables may be set
    /// (1: variability ≠ constant with initial exact or approx; 3: variability ≠ constant with
    /// initial exact, or an input; 6: an input, or a tunable parameter); 2: outputs and initial
    /// unknowns may be read; 7: always, the values are for debugging only; 8: always, the values
    /// are for debugging only unless the status is fmi2Terminated.
    If(u8),
}

/// One row of the standard's table.
#[derive(Clone, Copy, Debug)]
pub struct Row {
    pub func: Func,
    /// The C name
    pub name: &'static str,
    /// The cells, one per column of [`State::ALL`]: ' ' not allowed, 'x' allowed, a digit
    /// allowed under that condition (as printed in the standard)
    pub cells: &'static str,
}

impl Row {
    /// The cell of `state`.
    pub const fn cell(&self, state: State) -> Cell {
        match self.cells.as_bytes()[state as usize] {
            b' ' => Cell::No,
            b'x' => Cell::Yes,
            d => Cell::If(d - b'0'),
        }
    }
}

const fn row(func: Func, name: &'static str, cells: &'static str) -> Row {
    Row { func, name, cells }
}

/// The table of FMI 2.0.5 §4.2.4, as printed. Columns: startAndEnd, instantiated,
/// initializationMode, stepComplete, stepInProgress, stepFailed, stepCanceled, terminated,
/// error, fatal.
#[rustfmt::skip]
pub const TABLE: [Row; 34] = [
    //                                                           columns: sIMCPFXTEZ
    row(Func::GetTypesPlatform,         "fmi2GetTypesPlatform",         "xxxxxxxxx "),
    row(Func::GetVersion,               "fmi2GetVersion",               "xxxxxxxxx "),
    row(Func::SetDebugLogging,          "fmi2SetDebugLogging",          " xxxxxxxx "),
    row(Func::Instantiate,              "fmi2Instantiate",              "x         "),
    row(Func::FreeInstance,             "fmi2FreeInstance",             " xxx xxxx "),
    row(Func::SetupExperiment,          "fmi2SetupExperiment",          " x        "),
    row(Func::EnterInitializationMode,  "fmi2EnterInitializationMode",  " x        "),
    row(Func::ExitInitializationMode,   "fmi2ExitInitializationMode",   "  x       "),
    row(Func::Terminate,                "fmi2Terminate",                "   x x    "),
    row(Func::Reset,                    "fmi2Reset",                    " xxx xxxx "),
    row(Func::GetReal,                  "fmi2GetReal",                  "  2x 87x7 "),
    row(Func::GetInteger,               "fmi2GetInteger",               "  2x 87x7 "),
    row(Func::GetBoolean,               "fmi2GetBoolean",               "  2x 87x7 "),
    row(Func::GetString,                "fmi2GetString",                "  2x 87x7 "),
    row(Func::SetReal,                  "fmi2SetReal",                  " 136      "),
    row(Func::SetInteger,               "fmi2SetInteger",               " 136      "),
    row(Func::SetBoolean,               "fmi2SetBoolean",               " 136      "),
    row(Func::SetString,                "fmi2SetString",                " 136      "),
    row(Func::GetFMUstate,              "fmi2GetFMUstate",              " xxx 87x7 "),
    row(Func::SetFMUstate,              "fmi2SetFMUstate",              " xxx xxxx "),
    row(Func::FreeFMUstate,             "fmi2FreeFMUstate",             " xxx xxxx "),
    row(Func::SerializedFMUstateSize,   "fmi2SerializedFMUstateSize",   " xxx xxxx "),
    row(Func::SerializeFMUstate,        "fmi2SerializeFMUstate",        " xxx xxxx "),
    row(Func::DeSerializeFMUstate,      "fmi2DeSerializeFMUstate",      " xxx xxxx "),
    row(Func::GetDirectionalDerivative, "fmi2GetDirectionalDerivative", "  xx 87x7 "),
    row(Func::SetRealInputDerivatives,  "fmi2SetRealInputDerivatives",  " xxx      "),
    row(Func::GetRealOutputDerivatives, "fmi2GetRealOutputDerivatives", "   x 8xx7 "),
    row(Func::DoStep,                   "fmi2DoStep",                   "   x      "),
    row(Func::CancelStep,               "fmi2CancelStep",               "    x     "),
    row(Func::GetStatus,                "fmi2GetStatus",                "   xxx x  "),
    row(Func::GetRealStatus,            "fmi2GetRealStatus",            "   xxx x  "),
    row(Func::GetIntegerStatus,         "fmi2GetIntegerStatus",         "   xxx x  "),
    row(Func::GetBooleanStatus,         "fmi2GetBooleanStatus",         "   xxx x  "),
    row(Func::GetStringStatus,          "fmi2GetStringStatus",          "   xxx x  "),
];

// Row `i` is the function `i`, and every row has a cell per state: checked at compile time.
const _: () = {
    let mut i = 0;
    while i < TABLE.len() {
        assert!(TABLE[i].func as usize == i, "TABLE rows out of order");
        assert!(
            TABLE[i].cells.len() == State::ALL.len(),
            "a row of TABLE is not 10 cells"
        );
        i += 1;
    }
};

impl Func {
    /// Every function, in the table's order.
    pub const ALL: [Func; 34] = {
        let mut all = [Func::GetTypesPlatform; 34];
        let mut i = 0;
        while i < 34 {
            all[i] = TABLE[i].func;
            i += 1;
        }
        all
    };

    /// The function's row of [`TABLE`].
    pub const fn row(self) -> &'static Row {
        &TABLE[self as usize]
    }

    /// The function's C name.
    pub const fn name(self) -> &'static str {
        self.row().name
    }

    /// Whether the standard allows the call in `state` (a numbered condition counts as allowed:
    /// it restricts which variables, not whether the function may be called).
    pub const fn allowed_in(self, state: State) -> bool {
        !matches!(self.row().cell(state), Cell::No)
    }

    /// Whether the function takes no instance (`fmi2GetTypesPlatform`, `fmi2GetVersion`) or
    /// makes one (`fmi2Instantiate`).
    pub const fn without_instance(self) -> bool {
        matches!(
            self,
            Func::GetTypesPlatform | Func::GetVersion | Func::Instantiate
        )
    }
}

/// The standard's state after a call of `func` in `state` that returned `status`; `recorded` is
/// the state in which the FMU state given to `fmi2SetFMUstate` was recorded (needed for that
/// function only). A call the table forbids that returns fmi2Error is in error, as every call
/// that returns fmi2Error; with another status it changes nothing (the standard says nothing).
pub fn after(func: Func, state: State, status: c_int, recorded: Option<State>) -> State {
    match status {
        FATAL => return State::Fatal,
        ERROR => return State::Error,
        _ if !func.allowed_in(state) => return state,
        _ => {}
    }
    match (func, status) {
        (Func::DoStep, DISCARD) => State::StepFailed,
        (Func::DoStep, PENDING) => State::StepInProgress,
        (_, DISCARD | PENDING) => state,
        (_, OK | WARNING) => match func {
            Func::Instantiate => State::Instantiated,
            Func::FreeInstance => State::StartAndEnd,
            Func::EnterInitializationMode => State::InitializationMode,
            Func::ExitInitializationMode | Func::DoStep => State::StepComplete,
            Func::CancelStep => State::StepCanceled,
            Func::Terminate => State::Terminated,
            Func::Reset => State::Instantiated,
            Func::SetFMUstate => recorded.unwrap_or_else(|| {
                panic!(
                    "fmi2SetFMUstate in {}: in which state was the FMU state recorded?",
                    state.name()
                )
            }),
            _ => state,
        },
        (_, s) => panic!("{}: {s} is not an fmi2Status", func.name()),
    }
}

/// An FMU state (snapshot) as a test knows it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Recorded {
    /// The state the instance was in when the snapshot was taken
    pub state: State,
    /// Whether the instance had left initialization mode since it was instantiated or reset
    pub initialized: bool,
}

impl Recorded {
    /// A snapshot taken in `state` by an instance that got there the shortest legal way (error:
    /// straight from instantiated, as [`crate::calls::drive`] does).
    pub fn in_state(state: State) -> Recorded {
        Recorded {
            state,
            initialized: state.initialized().unwrap_or(false),
        }
    }
}

/// A way in which this FMU's state machine departs from the standard's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Deviation {
    /// A call the table forbids returns fmi2Error, logs "`<fn>`: Illegal call sequence (state
    /// `<state>`)" and leaves the state as it was (`src/fmi2/component.rs`, `with_component`); the
    /// standard: after fmi2Error the instance is in error.
    ForbiddenCallKeepsState,
    /// `fmi2SetFMUstate` puts the instance in stepComplete if the snapshot's instance had left
    /// initialization mode, else in instantiated (`src/fmi2/exports.rs`, `fmi2SetFMUstate`); the
    /// standard: in the state in which the snapshot was recorded. They differ for snapshots
    /// recorded in initializationMode, stepFailed, terminated and error.
    SetFmuStateByInitialization,
}

/// The departures of this FMU from the standard that the tests expect (see the module doc).
pub const DEVIATIONS: &[Deviation] = &[
    Deviation::ForbiddenCallKeepsState,
    Deviation::SetFmuStateByInitialization,
];

fn deviates(d: Deviation) -> bool {
    DEVIATIONS.contains(&d)
}

/// The state the tests expect of this FMU after an allowed call of `func` in `state` that
/// returned `status`: [`after`], except where [`DEVIATIONS`] says otherwise. `recorded`: the
/// snapshot given to `fmi2SetFMUstate`.
pub fn expected_after(
    func: Func,
    state: State,
    status: c_int,
    recorded: Option<Recorded>,
) -> State {
    assert!(
        func.allowed_in(state),
        "{} is forbidden in {}: see expected_after_forbidden",
        func.name(),
        state.name()
    );
    if func == Func::SetFMUstate
        && matches!(status, OK | WARNING)
        && deviates(Deviation::SetFmuStateByInitialization)
    {
        let r = recorded.unwrap_or_else(|| panic!("fmi2SetFMUstate needs the snapshot"));
        return if r.initialized {
            State::StepComplete
        } else {
            State::Instantiated
        };
    }
    after(func, state, status, recorded.map(|r| r.state))
}

/// The state the tests expect of this FMU after a call the table forbids in `state` (it returns
/// fmi2Error): error by the standard, `state` by [`Deviation::ForbiddenCallKeepsState`].
pub fn expected_after_forbidden(state: State) -> State {
    if deviates(Deviation::ForbiddenCallKeepsState) {
        state
    } else {
        State::Error
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn allowed(state: State) -> Vec<&'static str> {
        TABLE
            .iter()
            .filter(|r| r.func.allowed_in(state))
            .map(|r| r.name)
            .collect()
    }

    /// Facts the standard's text states outside the table, read against the table.
    #[test]
    fn the_table_agrees_with_the_text() {
        // "fmi2CancelStep: Can be called if fmi2DoStep returned fmi2Pending"
        assert_eq!(allowed(State::StepInProgress).len(), 9);
        assert!(Func::CancelStep.allowed_in(State::StepInProgress));
        // "It is not allowed to call any other function during a pending fmi2DoStep" (but for
        // the status functions, logging and the platform queries of the table)
        for name in allowed(State::StepInProgress) {
            assert!(
                name.contains("Status")
                    || [
                        "fmi2CancelStep",
                        "fmi2SetDebugLogging",
                        "fmi2GetTypesPlatform",
                        "fmi2GetVersion"
                    ]
                    .contains(&name),
                "{name}"
            );
        }
        // "Afterwards only calls to fmi2Reset, fmi2FreeInstance, or fmi2SetFMUstate are valid to
        // exit the step Canceled state"
        assert!(!Func::DoStep.allowed_in(State::StepCanceled));
        assert!(!Func::Terminate.allowed_in(State::StepCanceled));
        for f in [Func::Reset, Func::FreeInstance, Func::SetFMUstate] {
            assert!(f.allowed_in(State::StepCanceled));
        }
        // fmi2DoStep only where a step is complete; the last successful time can be asked after
        // a discarded step
        assert_eq!(
            State::ALL
                .iter()
                .filter(|&&s| Func::DoStep.allowed_in(s))
                .count(),
            1
        );
        assert!(Func::GetRealStatus.allowed_in(State::StepFailed));
        assert!(Func::Terminate.allowed_in(State::StepFailed));
        // only fmi2Instantiate (and the two queries) without an instance
        assert_eq!(
            allowed(State::StartAndEnd),
            ["fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate"]
        );
        assert!(allowed(State::Fatal).is_empty());
        assert_eq!(Func::ALL.len(), 34);
        assert!(Func::ALL.iter().enumerate().all(|(i, f)| *f as usize == i));
        assert_eq!(Func::GetReal.row().cell(State::StepFailed), Cell::If(8));
        assert_eq!(Func::SetReal.row().cell(State::StepComplete), Cell::If(6));
    }

    #[test]
    fn after_follows_figure_11() {
        use State::*;
        assert_eq!(after(Func::DoStep, StepComplete, OK, None), StepComplete);
        assert_eq!(
            after(Func::DoStep, StepComplete, WARNING, None),
            StepComplete
        );
        assert_eq!(after(Func::DoStep, StepComplete, DISCARD, None), StepFailed);
        assert_eq!(
            after(Func::DoStep, StepComplete, PENDING, None),
            StepInProgress
        );
        assert_eq!(after(Func::DoStep, StepComplete, ERROR, None), Error);
        assert_eq!(after(Func::DoStep, StepComplete, FATAL, None), Fatal);
        assert_eq!(after(Func::Terminate, StepFailed, OK, None), Terminated);
        assert_eq!(
            after(Func::GetStatus, StepFailed, DISCARD, None),
            StepFailed
        );
        assert_eq!(after(Func::Reset, Error, OK, None), Instantiated);
        assert_eq!(
            after(Func::CancelStep, StepInProgress, OK, None),
            StepCanceled
        );
        // redoing a discarded step: the state recorded at its start
        assert_eq!(
            after(Func::SetFMUstate, StepFailed, OK, Some(StepComplete)),
            StepComplete
        );
        assert_eq!(
            after(Func::SetFMUstate, StepComplete, OK, Some(StepFailed)),
            StepFailed
        );
        assert_eq!(after(Func::FreeInstance, Terminated, OK, None), StartAndEnd);
        assert_eq!(after(Func::DoStep, Instantiated, ERROR, None), Error);
    }

    /// The deviations differ from the standard exactly where their docs say.
    #[test]
    fn deviations_are_where_they_say() {
        use State::*;
        let reachable = [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ];
        let differ: Vec<State> = reachable
            .into_iter()
            .filter(|&s| {
                let r = Recorded::in_state(s);
                expected_after(Func::SetFMUstate, s, OK, Some(r))
                    != after(Func::SetFMUstate, s, OK, Some(s))
            })
            .collect();
        if deviates(Deviation::SetFmuStateByInitialization) {
            assert_eq!(differ, [InitializationMode, StepFailed, Terminated, Error]);
        } else {
            assert!(differ.is_empty(), "{differ:?}");
        }
        for s in reachable {
            let kept = deviates(Deviation::ForbiddenCallKeepsState);
            assert_eq!(expected_after_forbidden(s), if kept { s } else { Error });
            assert_eq!(after(Func::CancelStep, s, ERROR, None), Error);
        }
    }
}
