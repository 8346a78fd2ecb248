//! What an `fmi3Instance` points to ([`Component`]: the [`Instance`], its FMI 3.0 state, the
//! importer's callbacks, what `fmi3InstantiateCoSimulation` asked for, the enabled log
//! categories, the FMU-state snapshots it handed out), the logging through the importer's
//! `logMessage`, and [`with_component`]: the one entry path of every function that takes an
//! instance (panic guard, state-machine check, status and state bookkeeping). It is FMI 2.0's
//! component (`crate::fmi2::component`) for the FMI 3.0 callbacks and states, and shares its
//! array checks and the rule of the log categories.
//!
//! Nothing here is global: everything lives in the heap-allocated component, so instances can be
//! used from different threads (one thread per instance at a time, as FMI requires).
//!
//! The importer's callbacks are never called while the component is borrowed:
//!
//! - log messages are queued during a call and handed to `logMessage` when the call's work is
//!   done ([`deliver`]): a logger may call back into the instance that is logging, as in FMI
//!   2.0 (`crate::fmi2::component`);
//! - `fmi3DoStep` calls the intermediate-update callback between two segments of its step
//!   (`super::cosimulation`), with the instance in intermediate update mode: the callback may
//!   call the functions the state table allows there, each an ordinary call, and nothing else.
//!
//! Messages: the instance (`crate::instance`) words its errors in FMI 2.0's names; an FMI 3.0
//! instance's messages say the FMI 3.0 names instead ([`fmi3_text`]), so that a message always
//! names the function the importer called.

use std::borrow::Cow;
use std::ffi::CString;
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use super::states::{Func, Interface, State};
use super::types::{
    fmi3FMUState, fmi3Instance, fmi3InstanceEnvironment, fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback, fmi3Status,
};
use crate::fmi2::component::{
    all_categories, category_mask, panic_message, Category, Named, DELIVERY_LIMIT,
};
use crate::instance::{FmuError, Instance, Phase, Report, Step3};
use leadscrew_models::ModelKind;

/// Tag at the start of every [`Component`] (a best-effort check of the pointers we are given;
/// another tag than FMI 2.0's, so that an `fmi2Component` handed to an fmi3 function is refused).
const COMPONENT_MAGIC: u64 = 0x4c53_4633_2d43_4f4d; // "LSF3-COM"
/// Tag at the start of every [`Snapshot`].
const SNAPSHOT_MAGIC: u64 = 0x4c53_4633_2d53_4e50; // "LSF3-SNP"

impl Named for Func {
    fn c_name(self) -> &'static str {
        self.name()
    }
}

/// The FMI 2.0 names in an instance's message and their FMI 3.0 counterparts, most specific
/// first; whatever "fmi2" is left is then "fmi3" (the functions of the same name).
const RENAMES: &[(&str, &str)] = &[
    ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
    ("fmi2LastSuccessfulTime", "lastSuccessfulTime"),
    ("fmi2SetFMUstate", "fmi3SetFMUState"),
    ("fmi2GetFMUstate", "fmi3GetFMUState"),
    ("fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"),
    ("fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives"),
    ("fmi2GetReal", "fmi3GetFloat64"),
    ("fmi2SetReal", "fmi3SetFloat64"),
    ("fmi2GetInteger", "fmi3GetInt32"),
    ("fmi2SetInteger", "fmi3SetInt32"),
    ("fmi2Real", "fmi3Float64"),
    ("fmi2Integer", "fmi3Int32"),
    ("fmi2NewDiscreteStates", "fmi3UpdateDiscreteStates"),
    ("fmi2GetDerivatives", "fmi3GetContinuousStateDerivatives"),
    (
        "numberOfContinuousStates / numberOfEventIndicators of modelDescription.xml",
        "the ContinuousStateDerivative / EventIndicator elements of modelDescription.xml",
    ),
];

/// `message` in FMI 3.0's names (module doc).
pub(crate) fn fmi3_text(message: &str) -> Cow<'_, str> {
    if !message.contains("fmi2") && !message.contains("numberOf") {
        return Cow::Borrowed(message);
    }
    let mut text = message.to_string();
    for (from, to) in RENAMES {
        if text.contains(from) {
            text = text.replace(from, to);
        }
    }
    Cow::Owned(text.replace("fmi2", "fmi3"))
}

/// One queued message: status, category, text.
type Message = (fmi3Status, Category, String);

/// The importer's `logMessage`, as given to `fmi3Instantiate*`, which categories are enabled,
/// and the messages not yet handed to it.
pub(crate) struct Logger {
    callback: Option<fmi3LogMessageCallback>,
    env: fmi3InstanceEnvironment,
    enabled: u32,
    queue: Vec<Message>,
}

impl Logger {
    /// A logger; all categories enabled if `logging_on`, else none (errors and warnings are
    /// logged whatever the mask says, as FMI 2.0's and the Reference FMUs' are).
    pub(crate) fn new(
        callback: Option<fmi3LogMessageCallback>,
        env: fmi3InstanceEnvironment,
        logging_on: bool,
    ) -> Logger {
        Logger {
            callback,
            env,
            enabled: if logging_on { all_categories() } else { 0 },
            queue: Vec::new(),
        }
    }

    /// Whether messages of `category` reach the logger.
    pub(crate) fn enabled(&self, category: Category) -> bool {
        matches!(category, Category::StatusError | Category::StatusWarning)
            || self.enabled & category.bit() != 0
    }

    /// `fmi3SetDebugLogging` (the rule of FMI 2.0's, `category_mask`).
    pub(crate) fn set_categories(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        self.enabled = category_mask(self.enabled, on, names)?;
        Ok(())
    }

    /// Queues `message` (in FMI 3.0's names) under `category` if that category is enabled.
    pub(crate) fn log(&mut self, status: fmi3Status, category: Category, message: &str) {
        if self.enabled(category) && self.callback.is_some() {
            self.queue
                .push((status, category, fmi3_text(message).into_owned()));
        }
    }

    /// Like [`Logger::log`], formatting only if the category is enabled.
    pub(crate) fn log_fmt(&mut self, status: fmi3Status, category: Category, args: fmt::Arguments) {
        if self.enabled(category) && self.callback.is_some() {
            self.log(status, category, &args.to_string());
        }
    }

    /// Queues an error (always).
    pub(crate) fn error(&mut self, message: &str) {
        self.log(fmi3Status::fmi3Error, Category::StatusError, message);
    }

    /// The importer's `instanceEnvironment`, handed back to every callback.
    pub(crate) fn environment(&self) -> fmi3InstanceEnvironment {
        self.env
    }

    /// Hands the queued messages to the logger now: for a logger that belongs to no component
    /// (the one `fmi3Instantiate*` uses before there is an instance).
    pub(crate) fn flush(&mut self) {
        for (status, category, message) in std::mem::take(&mut self.queue) {
            emit(self.callback, self.env, status, category, &message);
        }
    }
}

/// Calls the importer's `logMessage` with one message (a NUL in it, which C cannot carry, is
/// written as `\0`).
fn emit(
    callback: Option<fmi3LogMessageCallback>,
    env: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: Category,
    message: &str,
) {
    let Some(log) = callback else {
        return;
    };
    let text = CString::new(message.replace('\0', "\\0")).unwrap_or_default();
    // SAFETY: `log` is the importer's fmi3LogMessageCallback; both strings are NUL-terminated
    // and outlive the call (FMI 3.0: the importer copies what it keeps).
    unsafe { log(env, status, category.c_name().as_ptr(), text.as_ptr()) }
}

/// Hands the messages queued in the component behind `p` to the importer's logger until none is
/// left, then frees the component if the logger asked for that meanwhile. Returns whether it was
/// freed. No reference to the component is held while the logger runs.
///
/// # Safety
/// `p` points to a live component that no reference is held to, and this is not itself a call
/// made from the logger during a delivery.
pub(crate) unsafe fn deliver(p: *mut Component) -> bool {
    let mut delivered = 0usize;
    loop {
        let (batch, callback, env) = {
            // SAFETY: `p` is live (it is only freed below) and no other reference exists.
            let comp = unsafe { &mut *p };
            if comp.logger.queue.is_empty() {
                break;
            }
            comp.delivering = true;
            let mut batch = std::mem::take(&mut comp.logger.queue);
            if delivered + batch.len() > DELIVERY_LIMIT {
                batch.truncate(DELIVERY_LIMIT.saturating_sub(delivered));
                batch.push((
                    fmi3Status::fmi3Warning,
                    Category::StatusWarning,
                    format!(
                        "more than {DELIVERY_LIMIT} log messages in one call (the logger calls back into the instance for each?): the rest are dropped"
                    ),
                ));
            }
            (batch, comp.logger.callback, comp.logger.env)
        };
        delivered += batch.len();
        for (status, category, message) in &batch {
            emit(callback, env, *status, *category, message);
        }
        if delivered > DELIVERY_LIMIT {
            // SAFETY: as above.
            unsafe { (*p).logger.queue.clear() };
            break;
        }
    }
    // SAFETY: as above; the delivery is over.
    let comp = unsafe { &mut *p };
    comp.delivering = false;
    if comp.free_requested {
        // SAFETY: `p` came from Box::into_raw in fmi3Instantiate*; the importer freed it from
        // its logger, so it is not used after this.
        unsafe { Component::free(p) };
        return true;
    }
    false
}

/// What `fmi3InstantiateCoSimulation` asked for.
#[derive(Clone, Debug, Default)]
pub(crate) struct CoSimulation {
    /// `eventModeUsed`
    pub(crate) event_mode_used: bool,
    /// `earlyReturnAllowed`
    pub(crate) early_return_allowed: bool,
    /// `requiredIntermediateVariables`: what the importer may get and set in intermediate
    /// update mode
    pub(crate) required: Vec<u32>,
    /// `intermediateUpdate`
    pub(crate) intermediate_update: Option<fmi3IntermediateUpdateCallback>,
}

/// An intermediate update in progress: what the callback was told, and what it did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Update {
    /// `intermediateVariableGetAllowed`
    pub(crate) get_allowed: bool,
    /// `intermediateVariableSetRequested`
    pub(crate) set_requested: bool,
    /// The importer has set an input during it
    pub(crate) inputs_set: bool,
}

/// An FMU state handed out by `fmi3GetFMUState`/`fmi3DeserializeFMUState`. `repr(C)`, so that
/// the magic is its first word.
#[repr(C)]
pub(crate) struct Snapshot {
    magic: u64,
    owner: usize,
    /// The state of the state machine it was taken in (`None`: deserialized)
    pub(crate) taken_in: Option<State>,
    pub(crate) instance: Instance,
}

/// The instance behind an `fmi3Instance`. `repr(C)`, so that the magic is its first word.
#[repr(C)]
pub(crate) struct Component {
    magic: u64,
    /// FMI state (the state machine)
    pub(crate) state: State,
    /// The interface it was instantiated for
    pub(crate) interface: Interface,
    /// The simulation instance
    pub(crate) instance: Instance,
    /// The importer's logger and the enabled categories
    pub(crate) logger: Logger,
    /// Co-Simulation: what the importer asked for at instantiation
    pub(crate) cs: CoSimulation,
    /// The intermediate update in progress (state intermediate update mode)
    pub(crate) update: Option<Update>,
    /// The `fmi3DoStep` in progress (between its segments)
    pub(crate) step: Option<Step3>,
    /// Addresses of the snapshots this component handed out and has not freed
    snapshots: Vec<usize>,
    /// Queued messages are being handed to the logger: a call now comes from the logger
    pub(crate) delivering: bool,
    /// `fmi3FreeInstance` was called from the logger: freed when the delivery ends
    pub(crate) free_requested: bool,
}

impl Component {
    /// A new component in state instantiated, serving `interface`.
    pub(crate) fn new(
        kind: ModelKind,
        logger: Logger,
        interface: Interface,
        cs: CoSimulation,
    ) -> Component {
        let instance = match interface {
            Interface::ModelExchange => Instance::new_model_exchange(kind),
            _ => Instance::new(kind),
        };
        let mut c = Component {
            magic: COMPONENT_MAGIC,
            state: State::Instantiated,
            interface,
            instance,
            logger,
            cs,
            update: None,
            step: None,
            snapshots: Vec::new(),
            delivering: false,
            free_requested: false,
        };
        c.sync_event_logging();
        c
    }

    /// The component behind `c`, or `None` for NULL or a pointer that is not an FMI 3.0
    /// component.
    ///
    /// # Safety
    /// `c` is NULL or a pointer returned by `fmi3Instantiate*` and not yet freed, and no other
    /// call uses the same component at the same time.
    pub(crate) unsafe fn from_ptr<'a>(c: fmi3Instance) -> Option<&'a mut Component> {
        let p = c.cast::<Component>();
        if p.is_null() || !p.is_aligned() {
            return None;
        }
        // SAFETY: non-NULL and aligned; by the contract it points to a live component (the
        // magic only catches gross misuse).
        let comp = unsafe { &mut *p };
        (comp.magic == COMPONENT_MAGIC).then_some(comp)
    }

    /// Frees the component and every snapshot it still owns (the magic wiped first, as FMI
    /// 2.0's).
    ///
    /// # Safety
    /// `c` was returned by `fmi3Instantiate*` (`Box::into_raw`) and is not used afterwards.
    pub(crate) unsafe fn free(c: *mut Component) {
        // SAFETY: by the contract, `c` came from Box::into_raw and is freed exactly once.
        let mut comp = unsafe { Box::from_raw(c) };
        // SAFETY: `comp.magic` is a valid, aligned u64 of the live box.
        unsafe { ptr::write_volatile(&mut comp.magic, 0) };
        for addr in std::mem::take(&mut comp.snapshots) {
            // SAFETY: every address in `snapshots` came from Box::into_raw of a Snapshot and is
            // removed from the list when that snapshot is freed, so each is freed once here.
            drop(unsafe { Box::from_raw(addr as *mut Snapshot) });
        }
    }

    /// Tells the instance whether its event log is wanted.
    pub(crate) fn sync_event_logging(&mut self) {
        let on = self.logger.enabled(Category::Events);
        self.instance.set_event_logging(on);
    }

    /// Hands the instance's pending event-log messages to the logger (`logEvents`).
    pub(crate) fn drain_events(&mut self) {
        while let Some(message) = self.instance.pop_log() {
            self.logger
                .log(fmi3Status::fmi3OK, Category::Events, &message);
        }
    }

    /// The `Phase` of a set in the current state (`None` where no set is allowed).
    pub(crate) fn phase(&self) -> Option<Phase> {
        match self.state {
            State::Instantiated => Some(Phase::Instantiated),
            State::InitializationMode => Some(Phase::Initialization),
            State::StepMode | State::ContinuousTimeMode | State::IntermediateUpdateMode => {
                Some(Phase::Stepping)
            }
            State::EventMode => Some(Phase::Event),
            _ => None,
        }
    }

    /// A new snapshot holding `instance`; returns the pointer for the importer.
    pub(crate) fn new_snapshot(
        &mut self,
        instance: Instance,
        taken_in: Option<State>,
    ) -> fmi3FMUState {
        let snapshot = Box::new(Snapshot {
            magic: SNAPSHOT_MAGIC,
            owner: self.address(),
            taken_in,
            instance,
        });
        let p = Box::into_raw(snapshot);
        self.snapshots.push(p as usize);
        p.cast()
    }

    /// The snapshot behind `p` if this component handed it out and has not freed it; a foreign
    /// or stale pointer is rejected without being dereferenced.
    pub(crate) fn snapshot(
        &mut self,
        p: fmi3FMUState,
        func: Func,
    ) -> Result<&mut Snapshot, FmuError> {
        if p.is_null() {
            return Err(FmuError::Error(format!(
                "{}: argument FMUState is NULL",
                func.name()
            )));
        }
        if !self.snapshots.contains(&(p as usize)) {
            return Err(FmuError::Error(format!(
                "{}: FMUState {p:p} was not returned by fmi3GetFMUState/fmi3DeserializeFMUState of this instance, or was freed",
                func.name()
            )));
        }
        // SAFETY: `p` is in `snapshots`: it came from Box::into_raw of a Snapshot of this
        // component and has not been freed; the component is borrowed mutably.
        let snapshot = unsafe { &mut *p.cast::<Snapshot>() };
        if snapshot.magic != SNAPSHOT_MAGIC || snapshot.owner != self.address() {
            return Err(FmuError::Error(format!(
                "{}: FMUState {p:p} is corrupted",
                func.name()
            )));
        }
        Ok(snapshot)
    }

    /// Frees snapshot `p` (checked as in [`Component::snapshot`]).
    pub(crate) fn free_snapshot(&mut self, p: fmi3FMUState, func: Func) -> Result<(), FmuError> {
        self.snapshot(p, func)?;
        if let Some(i) = self.snapshots.iter().position(|&a| a == p as usize) {
            self.snapshots.swap_remove(i);
            // SAFETY: `p` was in `snapshots`, so it came from Box::into_raw and is freed once.
            drop(unsafe { Box::from_raw(p.cast::<Snapshot>()) });
        }
        Ok(())
    }

    /// How many snapshots this component owns.
    #[cfg(test)]
    pub(crate) fn snapshot_count(&self) -> usize {
        self.snapshots.len()
    }

    fn address(&self) -> usize {
        self as *const Component as usize
    }

    /// The state an instance restored from an FMU state is in: instantiated if the state was
    /// taken before initialization ended; else the mode it was taken in where that is one to
    /// go on from (Co-Simulation: step or event mode; Model Exchange: event or continuous-time
    /// mode), otherwise (taken in initialization mode or terminated, or deserialized) step mode
    /// (Co-Simulation) or event mode (Model Exchange).
    pub(crate) fn restored_state(&self, initialized: bool, taken_in: Option<State>) -> State {
        if !initialized {
            return State::Instantiated;
        }
        match (self.interface, taken_in) {
            (
                Interface::ModelExchange,
                Some(s @ (State::EventMode | State::ContinuousTimeMode)),
            ) => s,
            (Interface::ModelExchange, _) => State::EventMode,
            (_, Some(State::EventMode)) if self.cs.event_mode_used => State::EventMode,
            _ => State::StepMode,
        }
    }

    /// Turns the outcome of a function body into the status to return: logs warnings, discards
    /// and errors, and moves to terminated on `fmi3Error`.
    pub(crate) fn finish(&mut self, result: Result<Report, FmuError>) -> fmi3Status {
        match result {
            Ok(Report::Ok) => fmi3Status::fmi3OK,
            Ok(Report::Warning(message)) => {
                self.logger
                    .log(fmi3Status::fmi3Warning, Category::StatusWarning, &message);
                fmi3Status::fmi3Warning
            }
            Err(FmuError::Discard(message)) => {
                self.logger
                    .log(fmi3Status::fmi3Discard, Category::StatusError, &message);
                fmi3Status::fmi3Discard
            }
            Err(FmuError::Error(message)) => {
                self.logger.error(&message);
                self.state = State::Terminated;
                self.update = None;
                self.step = None;
                fmi3Status::fmi3Error
            }
        }
    }

    /// The state-machine check: `Err` (already logged) if `func` may not be called now.
    pub(crate) fn check(&mut self, func: Func) -> Result<(), ()> {
        if let Some(only) = func.only_for() {
            if only != self.interface {
                self.logger.error(&format!(
                    "{}: Illegal call sequence: a {} function, and this instance was instantiated for {}",
                    func.name(),
                    only.name(),
                    self.interface.name()
                ));
                return Err(());
            }
        }
        if func.allowed_in(self.state) {
            Ok(())
        } else {
            self.logger.error(&format!(
                "{}: Illegal call sequence (state {})",
                func.name(),
                self.state.name()
            ));
            Err(())
        }
    }
}

/// The one path of every function that takes an instance (FMI 2.0's `with_component`):
/// NULL (or not an FMI 3.0 instance, or freed from the logger) → `fmi3Error`, nothing logged;
/// logs the call (`logCalls`); checks the state table (illegal → `fmi3Error`, logged, state
/// unchanged); runs `body`; hands the event log to the logger; turns the result into a status
/// (`fmi3Error` → terminated); then, with the component no longer borrowed, delivers the
/// messages (unless this call comes from the logger). A panic becomes `fmi3Error` with
/// "internal error" logged and state terminated; it never unwinds into C.
///
/// # Safety
/// As [`Component::from_ptr`]; `body` must uphold the safety of whatever it dereferences.
pub(crate) unsafe fn with_component(
    c: fmi3Instance,
    func: Func,
    args: fmt::Arguments,
    body: impl FnOnce(&mut Component) -> Result<Report, FmuError>,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { enter(c, func, Some(args), true, body) }
}

/// One part of a call that runs in parts (`fmi3DoStep`: its segments between intermediate
/// updates): as [`with_component`], with the call logged and the state checked only if `args`
/// is given, and the messages delivered only if `deliver_now`.
///
/// # Safety
/// As [`with_component`].
pub(crate) unsafe fn enter(
    c: fmi3Instance,
    func: Func,
    args: Option<fmt::Arguments>,
    deliver_now: bool,
    body: impl FnOnce(&mut Component) -> Result<Report, FmuError>,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    let Some(comp) = (unsafe { Component::from_ptr(c) }) else {
        return fmi3Status::fmi3Error;
    };
    if comp.free_requested {
        return fmi3Status::fmi3Error;
    }
    let from_logger = comp.delivering;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        if let Some(args) = args {
            comp.logger.log_fmt(
                fmi3Status::fmi3OK,
                Category::Calls,
                format_args!("{}({args})", func.name()),
            );
            if comp.check(func).is_err() {
                return fmi3Status::fmi3Error;
            }
        }
        let result = body(comp);
        comp.drain_events();
        comp.finish(result)
    }));
    let status = match outcome {
        Ok(status) => status,
        Err(payload) => {
            comp.state = State::Terminated;
            comp.update = None;
            comp.step = None;
            let message = format!(
                "{}: internal error: {}",
                func.name(),
                panic_message(&*payload)
            );
            comp.logger.error(&message);
            fmi3Status::fmi3Error
        }
    };
    if deliver_now && !from_logger {
        let p: *mut Component = comp;
        // SAFETY: `p` is the live component; `comp` is not used after this line.
        let _ = catch_unwind(AssertUnwindSafe(|| unsafe { deliver(p) }));
    }
    status
}
