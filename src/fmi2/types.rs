//! The C types of the FMI 2.0 headers (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`), laid out
//! exactly as C lays them out, for the "default" types platform.
//!
//! The enumerations that C passes *in* (`fmi2Type`, `fmi2StatusKind`) are transparent wrappers
//! of `c_int` with named constants rather than Rust enums: a caller may pass any integer, and an
//! out-of-range value in a Rust enum would be undefined behaviour. `fmi2Status` is only ever
//! produced by this library (returned, passed to the logger, written by `fmi2GetStatus`), so it
//! is a `#[repr(C)]` enum.

// The whole header is mirrored, used or not.
#![allow(dead_code)]

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance, a pointer returned by `fmi2Instantiate`.
pub type fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the master's pointer, handed back to its callbacks.
pub type fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: a snapshot, a pointer returned by `fmi2GetFMUstate`/`fmi2DeSerializeFMUstate`.
pub type fmi2FMUstate = *mut c_void;
/// `fmi2ValueReference`
pub type fmi2ValueReference = c_uint;
/// `fmi2Real`
pub type fmi2Real = f64;
/// `fmi2Integer`
pub type fmi2Integer = c_int;
/// `fmi2Boolean` (an `int`, 4 bytes)
pub type fmi2Boolean = c_int;
/// `fmi2Char`
pub type fmi2Char = c_char;
/// `fmi2String`
pub type fmi2String = *const fmi2Char;
/// `fmi2Byte`
pub type fmi2Byte = c_char;

/// `fmi2True`
pub const fmi2True: fmi2Boolean = 1;
/// `fmi2False`
pub const fmi2False: fmi2Boolean = 0;

/// `fmi2Status`
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum fmi2Status {
    /// all well
    fmi2OK = 0,
    /// things are not quite right, but the computation can continue
    fmi2Warning = 1,
    /// the call was not carried out (or the status is not available)
    fmi2Discard = 2,
    /// the instance must be reset or freed
    fmi2Error = 3,
    /// the model computations are irreparably corrupted (never returned here)
    fmi2Fatal = 4,
    /// an asynchronous step is running (never returned here)
    fmi2Pending = 5,
}

/// `fmi2Type`: `fmi2ModelExchange` (0) or `fmi2CoSimulation` (1).
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct fmi2Type(pub c_int);

impl fmi2Type {
    /// `fmi2ModelExchange` (not provided by these FMUs)
    pub const fmi2ModelExchange: fmi2Type = fmi2Type(0);
    /// `fmi2CoSimulation`
    pub const fmi2CoSimulation: fmi2Type = fmi2Type(1);
}

/// `fmi2StatusKind`: which status `fmi2Get*Status` is asked for.
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct fmi2StatusKind(pub c_int);

impl fmi2StatusKind {
    /// `fmi2DoStepStatus` (for `fmi2GetStatus`)
    pub const fmi2DoStepStatus: fmi2StatusKind = fmi2StatusKind(0);
    /// `fmi2PendingStatus` (for `fmi2GetStringStatus`)
    pub const fmi2PendingStatus: fmi2StatusKind = fmi2StatusKind(1);
    /// `fmi2LastSuccessfulTime` (for `fmi2GetRealStatus`)
    pub const fmi2LastSuccessfulTime: fmi2StatusKind = fmi2StatusKind(2);
    /// `fmi2Terminated` (for `fmi2GetBooleanStatus`)
    pub const fmi2Terminated: fmi2StatusKind = fmi2StatusKind(3);

    /// The constant's name, or `None` for a value that is not an `fmi2StatusKind`.
    pub fn name(self) -> Option<&'static str> {
        Some(match self.0 {
            0 => "fmi2DoStepStatus",
            1 => "fmi2PendingStatus",
            2 => "fmi2LastSuccessfulTime",
            3 => "fmi2Terminated",
            _ => return None,
        })
    }
}

/// `fmi2CallbackLogger`: `void logger(fmi2ComponentEnvironment, fmi2String instanceName,
/// fmi2Status, fmi2String category, fmi2String message, ...)`; `message` is a printf format.
pub type fmi2CallbackLogger = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);
/// `fmi2CallbackAllocateMemory`: `void* allocateMemory(size_t nobj, size_t size)`
pub type fmi2CallbackAllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory`: `void freeMemory(void* obj)`
pub type fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
/// `fmi2StepFinished`: `void stepFinished(fmi2ComponentEnvironment, fmi2Status)`
pub type fmi2StepFinished = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status);

/// `fmi2CallbackFunctions`; `fmi2Instantiate` copies it (the master need not keep it alive).
/// Any of the function pointers may be NULL: this library allocates with Rust's allocator, never
/// calls `stepFinished` (steps are synchronous), and logs nothing without a logger.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct fmi2CallbackFunctions {
    /// The logger, or NULL
    pub logger: Option<fmi2CallbackLogger>,
    /// Not used
    pub allocateMemory: Option<fmi2CallbackAllocateMemory>,
    /// Not used
    pub freeMemory: Option<fmi2CallbackFreeMemory>,
    /// Not used (no asynchronous steps)
    pub stepFinished: Option<fmi2StepFinished>,
    /// Handed back to the logger
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// `fmi2EventInfo` of `fmi2NewDiscreteStates` (Model Exchange).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct fmi2EventInfo {
    pub newDiscreteStatesNeeded: fmi2Boolean,
    pub terminateSimulation: fmi2Boolean,
    pub nominalsOfContinuousStatesChanged: fmi2Boolean,
    pub valuesOfContinuousStatesChanged: fmi2Boolean,
    pub nextEventTimeDefined: fmi2Boolean,
    pub nextEventTime: fmi2Real,
}
