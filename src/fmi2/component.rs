//! What an `fmi2Component` points to ([`Component`]: the [`Instance`], its FMI state, the copied
//! callbacks, the enabled log categories, the FMU-state snapshots it handed out), the logging
//! through the master's logger, and [`with_component`]: the one entry path of every function that
//! takes a component (panic guard, state-machine check, status and state bookkeeping).
//!
//! Nothing here is global: everything lives in the heap-allocated component, so instances can be
//! used from different threads (one thread per instance at a time, as FMI requires).
//!
//! The master's logger is never called while the component is borrowed: messages are queued
//! during a call and handed to the logger when the call's work is done ([`deliver`]). A logger
//! may therefore call back into the same instance (to read a value for its message, or even to
//! free it): such a call is an ordinary call made between two messages. Its own messages join
//! the queue; a `fmi2FreeInstance` made from the logger takes effect when the delivery ends, and
//! the instance refuses every other call from then on.

use std::any::Any;
use std::ffi::{c_void, CStr, CString};
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use super::states::{Func, Interface, State};
use super::types::{fmi2CallbackFunctions, fmi2Component, fmi2FMUstate, fmi2Status};
use crate::instance::{FmuError, Instance, Phase, Report};
use leadscrew_models::table::LOG_CATEGORIES;
use leadscrew_models::ModelKind;

/// Tag at the start of every [`Component`] (a best-effort check of the pointers we are given).
const COMPONENT_MAGIC: u64 = 0x4c53_4655_2d43_4f4d; // "LSFU-COM"
/// Tag at the start of every [`Snapshot`].
const SNAPSHOT_MAGIC: u64 = 0x4c53_4655_2d53_4e50; // "LSFU-SNP"

/// A log category of `LOG_CATEGORIES`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Category {
    /// `logStatusError`: always logged
    StatusError,
    /// `logStatusWarning`: always logged
    StatusWarning,
    /// `logEvents`: the instance's event log
    Events,
    /// `logCalls`: every call with its arguments
    Calls,
}

impl Category {
    /// Every category (for the tests).
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) const ALL: [Category; 4] = [
        Category::StatusError,
        Category::StatusWarning,
        Category::Events,
        Category::Calls,
    ];

    /// The name, NUL-terminated for the logger.
    pub(crate) const fn c_name(self) -> &'static CStr {
        match self {
            Category::StatusError => c"logStatusError",
            Category::StatusWarning => c"logStatusWarning",
            Category::Events => c"logEvents",
            Category::Calls => c"logCalls",
        }
    }

    /// The category's bit in [`Logger`]'s mask: its position in `LOG_CATEGORIES` (0 if it is
    /// missing there, which a unit test rules out).
    pub(crate) fn bit(self) -> u32 {
        let name = self.c_name().to_bytes();
        LOG_CATEGORIES
            .iter()
            .position(|(n, _)| n.as_bytes() == name)
            .map_or(0, |i| 1u32 << i)
    }
}

/// Bits of every category of `LOG_CATEGORIES`.
pub(crate) fn all_categories() -> u32 {
    (1u32 << LOG_CATEGORIES.len()) - 1
}

/// The mask of enabled categories after a `SetDebugLogging` call (`fmi2SetDebugLogging`,
/// `fmi3SetDebugLogging`: the same rule) on the mask `enabled`: `names` empty → every
/// category on or off; otherwise, on: exactly those categories (the standard: "only debug
/// messages according to the categories argument shall be printed"), off: those categories
/// off. An unknown name is an error, and changes nothing.
pub(crate) fn category_mask(enabled: u32, on: bool, names: &[&str]) -> Result<u32, String> {
    let mut mask = 0u32;
    for name in names {
        match LOG_CATEGORIES.iter().position(|(n, _)| n == name) {
            Some(i) => mask |= 1 << i,
            None => {
                let known: Vec<&str> = LOG_CATEGORIES.iter().map(|(n, _)| *n).collect();
                return Err(format!(
                    "unknown log category \"{name}\" (known: {})",
                    known.join(", ")
                ));
            }
        }
    }
    Ok(match (names.is_empty(), on) {
        (true, true) => all_categories(),
        (true, false) => 0,
        (false, true) => mask,
        (false, false) => enabled & !mask,
    })
}

/// `message` as a printf format that prints `message`: every '%' doubled (and a NUL, which C
/// cannot carry, written as `\0`).
pub(crate) fn escape_format(message: &str) -> CString {
    let text = message.replace('%', "%%").replace('\0', "\\0");
    CString::new(text).unwrap_or_default()
}

/// Most messages one call hands to the logger (the messages of calls the logger makes back
/// into the instance included): a logger that calls back for every message it receives, with
/// `logCalls` enabled, would otherwise never run out of messages.
pub(crate) const DELIVERY_LIMIT: usize = 10_000;

/// One queued message: status, category, text.
type Message = (fmi2Status, Category, String);

/// The master's logger, as copied at `fmi2Instantiate`, which categories are enabled, and the
/// messages not yet handed to it.
pub(crate) struct Logger {
    callbacks: fmi2CallbackFunctions,
    name: CString,
    enabled: u32,
    queue: Vec<Message>,
}

impl Logger {
    /// A logger for instance `name`; all categories enabled if `logging_on`, else none (errors
    /// and warnings are logged whatever the mask says).
    pub(crate) fn new(callbacks: fmi2CallbackFunctions, name: CString, logging_on: bool) -> Logger {
        Logger {
            callbacks,
            name,
            enabled: if logging_on { all_categories() } else { 0 },
            queue: Vec::new(),
        }
    }

    /// Whether messages of `category` reach the logger.
    pub(crate) fn enabled(&self, category: Category) -> bool {
        // A status other than fmi2OK always comes with its reason: errors and warnings (a clamped
        // tolerance) reach the logger without debug logging; the mask selects the debug output.
        matches!(category, Category::StatusError | Category::StatusWarning)
            || self.enabled & category.bit() != 0
    }

    /// `fmi2SetDebugLogging`: `names` empty → every category on or off; otherwise, on:
    /// exactly those categories (the standard: "only debug messages according to the categories
    /// argument shall be printed"), off: those categories off. An unknown name changes nothing.
    pub(crate) fn set_categories(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        self.enabled = category_mask(self.enabled, on, names)?;
        Ok(())
    }

    /// Queues `message` under `category` if that category is enabled (errors always).
    pub(crate) fn log(&mut self, status: fmi2Status, category: Category, message: &str) {
        if self.enabled(category) && self.callbacks.logger.is_some() {
            self.queue.push((status, category, message.to_string()));
        }
    }

    /// Like [`Logger::log`], formatting only if the category is enabled.
    pub(crate) fn log_fmt(&mut self, status: fmi2Status, category: Category, args: fmt::Arguments) {
        if self.enabled(category) && self.callbacks.logger.is_some() {
            self.queue.push((status, category, args.to_string()));
        }
    }

    /// Queues an error (always).
    pub(crate) fn error(&mut self, message: &str) {
        self.log(fmi2Status::fmi2Error, Category::StatusError, message);
    }

    /// Hands the queued messages to the logger now: for a logger that belongs to no component
    /// (the one `fmi2Instantiate` uses before there is an instance).
    pub(crate) fn flush(&mut self) {
        for (status, category, message) in std::mem::take(&mut self.queue) {
            emit(&self.callbacks, &self.name, status, category, &message);
        }
    }
}

/// Calls the master's logger with one message.
fn emit(
    callbacks: &fmi2CallbackFunctions,
    name: &CStr,
    status: fmi2Status,
    category: Category,
    message: &str,
) {
    let Some(logger) = callbacks.logger else {
        return;
    };
    let format = escape_format(message);
    // SAFETY: `logger` is the master's fmi2CallbackLogger (copied at instantiation); every
    // string passed is NUL-terminated and outlives the call, and `format` has no conversion
    // specification left (every '%' is doubled), so the logger reads no variadic argument.
    unsafe {
        logger(
            callbacks.componentEnvironment,
            name.as_ptr(),
            status,
            category.c_name().as_ptr(),
            format.as_ptr(),
        )
    }
}

/// Hands the messages queued in the component behind `p` to the master's logger, until none is
/// left (the logger's own calls back into the instance may queue more), then frees the
/// component if the logger asked for that meanwhile. Returns whether it was freed. No reference
/// to the component is held while the logger runs.
///
/// # Safety
/// `p` points to a live component (from `fmi2Instantiate`) that no reference is held to, and
/// this is not itself a call made from the logger during a delivery.
pub(crate) unsafe fn deliver(p: *mut Component) -> bool {
    let mut delivered = 0usize;
    loop {
        let (batch, callbacks, name) = {
            // SAFETY: `p` is live (it is only freed below, at the end of the delivery) and no
            // other reference to it exists between the logger's calls.
            let comp = unsafe { &mut *p };
            if comp.logger.queue.is_empty() {
                break;
            }
            comp.delivering = true;
            let mut batch = std::mem::take(&mut comp.logger.queue);
            if delivered + batch.len() > DELIVERY_LIMIT {
                batch.truncate(DELIVERY_LIMIT.saturating_sub(delivered));
                batch.push((
                    fmi2Status::fmi2Warning,
                    Category::StatusWarning,
                    format!(
                        "more than {DELIVERY_LIMIT} log messages in one call (the logger calls back into the instance for each?): the rest are dropped"
                    ),
                ));
            }
            (batch, comp.logger.callbacks, comp.logger.name.clone())
        };
        delivered += batch.len();
        for (status, category, message) in &batch {
            emit(&callbacks, &name, *status, *category, message);
        }
        if delivered > DELIVERY_LIMIT {
            // SAFETY: as above.
            unsafe { (*p).logger.queue.clear() };
            break;
        }
    }
    // SAFETY: as above; the delivery is over, so no logger call is running.
    let comp = unsafe { &mut *p };
    comp.delivering = false;
    if comp.free_requested {
        // SAFETY: `p` came from Box::into_raw in fmi2Instantiate; the master has freed it (from
        // its logger), so it is not used after this.
        unsafe { Component::free(p) };
        return true;
    }
    false
}

/// An FMU state handed out by `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate`. `repr(C)`, so that
/// the magic is its first word: a check of a foreign pointer reads no further than that.
#[repr(C)]
pub(crate) struct Snapshot {
    magic: u64,
    owner: usize,
    pub(crate) instance: Instance,
}

/// The instance behind an `fmi2Component`. `repr(C)`, so that the magic is its first word: the
/// check of a pointer that is not a component reads 8 bytes, not a word deep inside a block that
/// may be shorter (Rust's own layout had put it 4 KiB in).
#[repr(C)]
pub(crate) struct Component {
    magic: u64,
    /// FMI state (the state machine)
    pub(crate) state: State,
    /// The simulation instance
    pub(crate) instance: Instance,
    /// The master's logger and the enabled categories
    pub(crate) logger: Logger,
    /// Addresses of the snapshots this component handed out and has not freed
    snapshots: Vec<usize>,
    /// Queued messages are being handed to the logger: a call now comes from the logger
    pub(crate) delivering: bool,
    /// `fmi2FreeInstance` was called from the logger: freed when the delivery ends, and every
    /// call until then is refused
    pub(crate) free_requested: bool,
}

impl Component {
    /// A new component in state `instantiated`, serving `interface`.
    pub(crate) fn new(kind: ModelKind, logger: Logger, interface: Interface) -> Component {
        let instance = match interface {
            Interface::CoSimulation => Instance::new(kind),
            Interface::ModelExchange => Instance::new_model_exchange(kind),
        };
        let mut c = Component {
            magic: COMPONENT_MAGIC,
            state: State::Instantiated,
            instance,
            logger,
            snapshots: Vec::new(),
            delivering: false,
            free_requested: false,
        };
        c.sync_event_logging();
        c
    }

    /// The component behind `c`, or `None` for NULL or a pointer that is not a component.
    ///
    /// # Safety
    /// `c` is NULL or a pointer returned by `fmi2Instantiate` and not yet freed, and no other
    /// call uses the same component at the same time.
    pub(crate) unsafe fn from_ptr<'a>(c: fmi2Component) -> Option<&'a mut Component> {
        let p = c.cast::<Component>();
        if p.is_null() || !p.is_aligned() {
            return None;
        }
        // SAFETY: non-NULL and aligned; by the contract above it points to a live Component
        // (the magic only catches gross misuse, it cannot make a wild pointer safe).
        let comp = unsafe { &mut *p };
        (comp.magic == COMPONENT_MAGIC).then_some(comp)
    }

    /// Frees the component and every snapshot it still owns. The magic is wiped first (a
    /// volatile write, which the compiler cannot drop as a dead store): a master that calls
    /// again with the freed pointer — `fmi2FreeInstance` twice is a classic — then gets the
    /// "not a component" answer instead of a double free, as long as the allocator has not
    /// handed the memory out again (best effort, like the magic itself).
    ///
    /// # Safety
    /// `c` was returned by `fmi2Instantiate` (`Box::into_raw`) and is not used afterwards.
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

    /// Tells the instance whether its event log is wanted (after every change of the mask or
    /// replacement of the instance).
    pub(crate) fn sync_event_logging(&mut self) {
        let on = self.logger.enabled(Category::Events);
        self.instance.set_event_logging(on);
    }

    /// Hands the instance's pending event-log messages to the logger (`logEvents`).
    pub(crate) fn drain_events(&mut self) {
        while let Some(message) = self.instance.pop_log() {
            self.logger
                .log(fmi2Status::fmi2OK, Category::Events, &message);
        }
    }

    /// The `Phase` of a `set` in the current state (`None` where no set is allowed).
    pub(crate) fn phase(&self) -> Option<Phase> {
        match self.state {
            State::Instantiated => Some(Phase::Instantiated),
            State::InitializationMode => Some(Phase::Initialization),
            State::StepComplete | State::ContinuousTimeMode => Some(Phase::Stepping),
            State::EventMode => Some(Phase::Event),
            _ => None,
        }
    }

    /// A new snapshot holding `instance`; returns the pointer for the master.
    pub(crate) fn new_snapshot(&mut self, instance: Instance) -> fmi2FMUstate {
        let snapshot = Box::new(Snapshot {
            magic: SNAPSHOT_MAGIC,
            owner: self.address(),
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
        p: fmi2FMUstate,
        func: Func,
    ) -> Result<&mut Snapshot, FmuError> {
        if p.is_null() {
            return Err(FmuError::Error(format!(
                "{}: argument FMUstate is NULL",
                func.name()
            )));
        }
        if !self.snapshots.contains(&(p as usize)) {
            return Err(FmuError::Error(format!(
                "{}: FMUstate {p:p} was not returned by fmi2GetFMUstate/fmi2DeSerializeFMUstate of this instance, or was freed",
                func.name()
            )));
        }
        // SAFETY: `p` is in `snapshots`: it came from Box::into_raw of a Snapshot of this
        // component and has not been freed; the component is borrowed mutably, so nothing else
        // reaches the snapshot meanwhile.
        let snapshot = unsafe { &mut *p.cast::<Snapshot>() };
        if snapshot.magic != SNAPSHOT_MAGIC || snapshot.owner != self.address() {
            return Err(FmuError::Error(format!(
                "{}: FMUstate {p:p} is corrupted",
                func.name()
            )));
        }
        Ok(snapshot)
    }

    /// Frees snapshot `p` (checked as in [`Component::snapshot`]).
    pub(crate) fn free_snapshot(&mut self, p: fmi2FMUstate, func: Func) -> Result<(), FmuError> {
        self.snapshot(p, func)?;
        if let Some(i) = self.snapshots.iter().position(|&a| a == p as usize) {
            self.snapshots.swap_remove(i);
            // SAFETY: `p` was in `snapshots` (checked above), so it came from Box::into_raw and is
            // freed exactly once: it is no longer in the list.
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

    /// Turns the outcome of a function body into the status to return: logs warnings, discards
    /// and errors, and moves to `error` on `fmi2Error`.
    fn finish(&mut self, result: Result<Report, FmuError>) -> fmi2Status {
        match result {
            Ok(Report::Ok) => fmi2Status::fmi2OK,
            Ok(Report::Warning(message)) => {
                self.logger
                    .log(fmi2Status::fmi2Warning, Category::StatusWarning, &message);
                fmi2Status::fmi2Warning
            }
            Err(FmuError::Discard(message)) => {
                self.logger
                    .log(fmi2Status::fmi2Discard, Category::StatusError, &message);
                fmi2Status::fmi2Discard
            }
            Err(FmuError::Error(message)) => {
                self.logger.error(&message);
                self.state = State::Error;
                fmi2Status::fmi2Error
            }
        }
    }

    /// The interface this instance serves.
    pub(crate) fn interface(&self) -> Interface {
        if self.instance.is_model_exchange() {
            Interface::ModelExchange
        } else {
            Interface::CoSimulation
        }
    }

    /// The state an initialized instance restored from an FMU state is in: Co-Simulation
    /// stepComplete; Model Exchange the mode it was in (event or continuous-time mode), event
    /// mode when it came from elsewhere.
    pub(crate) fn restored_state(&self) -> State {
        match (self.interface(), self.state) {
            (Interface::CoSimulation, _) => State::StepComplete,
            (_, s @ (State::EventMode | State::ContinuousTimeMode)) => s,
            _ => State::EventMode,
        }
    }

    /// The state-machine check: `Err` (already logged) if `func` may not be called now.
    pub(crate) fn check(&mut self, func: Func) -> Result<(), ()> {
        if let Some(only) = func.only_for() {
            if only != self.interface() {
                let (theirs, ours) = match only {
                    Interface::CoSimulation => ("Co-Simulation", "Model Exchange"),
                    Interface::ModelExchange => ("Model Exchange", "Co-Simulation"),
                };
                self.logger.error(&format!(
                    "{}: Illegal call sequence: a {theirs} function, and this instance was instantiated for {ours}",
                    func.name()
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

/// The text of a panic payload.
pub(crate) fn panic_message(payload: &(dyn Any + Send)) -> &str {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s
    } else {
        "panic"
    }
}

/// Runs `f`, turning a panic into `on_panic` (for the functions without a component).
pub(crate) fn guard<R>(on_panic: R, f: impl FnOnce() -> R) -> R {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(on_panic)
}

/// The one path of every function that takes a component:
/// NULL (or not a component, or freed from the logger) → `fmi2Error`, nothing logged;
/// logs the call (`logCalls`, with `args`); checks the state table (illegal → `fmi2Error`, logged,
/// state unchanged); runs `body`; hands the instance's event log to the logger; turns the result
/// into a status (warnings, discards and errors logged; `fmi2Error` → state `error`); and then,
/// with the component no longer borrowed, delivers the call's messages to the logger (unless
/// this call comes from the logger: the delivery under way takes them). A panic anywhere
/// becomes `fmi2Error` with "internal error" logged and state `error`; it never unwinds into C.
///
/// # Safety
/// As [`Component::from_ptr`]; `body` must uphold the safety of whatever it dereferences.
pub(crate) unsafe fn with_component(
    c: fmi2Component,
    func: Func,
    args: fmt::Arguments,
    body: impl FnOnce(&mut Component) -> Result<Report, FmuError>,
) -> fmi2Status {
    // SAFETY: forwarded contract of this function.
    let Some(comp) = (unsafe { Component::from_ptr(c) }) else {
        return fmi2Status::fmi2Error;
    };
    if comp.free_requested {
        return fmi2Status::fmi2Error;
    }
    let from_logger = comp.delivering;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        comp.logger.log_fmt(
            fmi2Status::fmi2OK,
            Category::Calls,
            format_args!("{}({args})", func.name()),
        );
        if comp.check(func).is_err() {
            return fmi2Status::fmi2Error;
        }
        let result = body(comp);
        comp.drain_events();
        comp.finish(result)
    }));
    let status = match outcome {
        Ok(status) => status,
        Err(payload) => {
            comp.state = State::Error;
            let message = format!(
                "{}: internal error: {}",
                func.name(),
                panic_message(&*payload)
            );
            comp.logger.error(&message);
            fmi2Status::fmi2Error
        }
    };
    if !from_logger {
        let p: *mut Component = comp;
        // SAFETY: `p` is the live component; `comp` is not used after this line. The logger is
        // C and cannot unwind; the guard catches a panic of the delivery itself.
        let _ = catch_unwind(AssertUnwindSafe(|| unsafe { deliver(p) }));
    }
    status
}

/// The input array `p` of `n` elements as a slice; NULL with `n > 0` is an error naming the
/// function and the argument (`n == 0` accepts anything, NULL included).
///
/// # Safety
/// If `n > 0` and `p` is not NULL, `p` points to `n` initialized elements that stay unchanged
/// during the call.
pub(crate) unsafe fn in_array<'a, T, F: Named>(
    p: *const T,
    n: usize,
    func: F,
    arg: &str,
) -> Result<&'a [T], FmuError> {
    if n == 0 {
        return Ok(&[]);
    }
    check_array(
        p.cast(),
        n,
        std::mem::size_of::<T>(),
        std::mem::align_of::<T>(),
        func,
        arg,
    )?;
    // SAFETY: non-NULL, aligned, of n elements by the contract, n * size <= isize::MAX (checked).
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// Checks the output array `p` of `n` elements (as [`in_array`]); the caller writes it element
/// by element.
pub(crate) fn out_array<T, F: Named>(
    p: *mut T,
    n: usize,
    func: F,
    arg: &str,
) -> Result<(), FmuError> {
    if n == 0 {
        return Ok(());
    }
    check_array(
        p.cast_const().cast(),
        n,
        std::mem::size_of::<T>(),
        std::mem::align_of::<T>(),
        func,
        arg,
    )
}

fn check_array<F: Named>(
    p: *const c_void,
    n: usize,
    size: usize,
    align: usize,
    func: F,
    arg: &str,
) -> Result<(), FmuError> {
    if p.is_null() {
        return Err(FmuError::Error(format!(
            "{}: argument {arg} is NULL but has {n} elements",
            func.c_name()
        )));
    }
    if (p as usize) % align != 0 {
        return Err(FmuError::Error(format!(
            "{}: argument {arg} = {p:p} is not aligned for its type",
            func.c_name()
        )));
    }
    if n.checked_mul(size)
        .is_none_or(|bytes| bytes > isize::MAX as usize)
    {
        return Err(FmuError::Error(format!(
            "{}: argument {arg}: {n} elements is too many",
            func.c_name()
        )));
    }
    Ok(())
}

/// A function of the C ABI that an argument's error message names: FMI 2.0's and FMI 3.0's
/// share the checks of the arrays here.
pub(crate) trait Named: Copy {
    /// The function's C name.
    fn c_name(self) -> &'static str;
}

impl Named for Func {
    fn c_name(self) -> &'static str {
        self.name()
    }
}

/// A NUL-terminated C string as text (lossy), or `None` for NULL.
///
/// # Safety
/// `s` is NULL or points to a NUL-terminated string.
pub(crate) unsafe fn c_text(s: *const std::ffi::c_char) -> Option<String> {
    if s.is_null() {
        return None;
    }
    // SAFETY: non-NULL and NUL-terminated by the contract.
    Some(unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
}
