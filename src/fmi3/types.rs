//! The C types of the FMI 3.0 headers (`fmi3PlatformTypes.h`, `fmi3FunctionTypes.h`), laid out
//! as C lays them out.
//!
//! `fmi3Boolean` is C's `bool`: one byte, 0 or 1. A `bool` that C hands in holding another
//! value would be undefined behaviour as a Rust `bool`, so every `fmi3Boolean` crossing the
//! boundary is a `u8` here ([`fmi3Boolean`]): read as "not 0", written as 0 or 1. The
//! enumerations C passes in (`fmi3DependencyKind`, `fmi3IntervalQualifier` are only passed
//! out, and never by this library) need no wrapper; `fmi3Status` is only produced here.

// The whole header is mirrored, used or not.
#![allow(dead_code)]

use std::ffi::{c_char, c_void};

/// `fmi3Instance`: the instance, a pointer returned by `fmi3Instantiate*`.
pub type fmi3Instance = *mut c_void;
/// `fmi3InstanceEnvironment`: the importer's pointer, handed back to its callbacks.
pub type fmi3InstanceEnvironment = *mut c_void;
/// `fmi3FMUState`: a snapshot, a pointer returned by `fmi3GetFMUState`/`fmi3DeserializeFMUState`.
pub type fmi3FMUState = *mut c_void;
/// `fmi3ValueReference`
pub type fmi3ValueReference = u32;
/// `fmi3Float32`
pub type fmi3Float32 = f32;
/// `fmi3Float64`
pub type fmi3Float64 = f64;
/// `fmi3Int8`
pub type fmi3Int8 = i8;
/// `fmi3UInt8`
pub type fmi3UInt8 = u8;
/// `fmi3Int16`
pub type fmi3Int16 = i16;
/// `fmi3UInt16`
pub type fmi3UInt16 = u16;
/// `fmi3Int32`
pub type fmi3Int32 = i32;
/// `fmi3UInt32`
pub type fmi3UInt32 = u32;
/// `fmi3Int64`
pub type fmi3Int64 = i64;
/// `fmi3UInt64`
pub type fmi3UInt64 = u64;
/// `fmi3Boolean`: C's `bool`, as a byte (module doc)
pub type fmi3Boolean = u8;
/// `fmi3Char`
pub type fmi3Char = c_char;
/// `fmi3String`
pub type fmi3String = *const fmi3Char;
/// `fmi3Byte`
pub type fmi3Byte = u8;
/// `fmi3Binary`
pub type fmi3Binary = *const fmi3Byte;
/// `fmi3Clock`: C's `bool`, as a byte
pub type fmi3Clock = u8;

/// `fmi3True`
pub const fmi3True: fmi3Boolean = 1;
/// `fmi3False`
pub const fmi3False: fmi3Boolean = 0;

/// `fmi3Status`
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum fmi3Status {
    /// all well
    fmi3OK = 0,
    /// things are not quite right, but the computation can continue
    fmi3Warning = 1,
    /// the call was not carried out; the FMU is as before the call
    fmi3Discard = 2,
    /// the call failed: the instance is in Terminated
    fmi3Error = 3,
    /// the instance is irreparably corrupted (never returned here)
    fmi3Fatal = 4,
}

/// `fmi3DependencyKind` (of `fmi3GetVariableDependencies`, which is not provided).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum fmi3DependencyKind {
    fmi3Independent = 0,
    fmi3Constant = 1,
    fmi3Fixed = 2,
    fmi3Tunable = 3,
    fmi3Discrete = 4,
    fmi3Dependent = 5,
}

/// `fmi3IntervalQualifier` (of the clock functions, which do not apply).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[allow(clippy::enum_variant_names)]
pub enum fmi3IntervalQualifier {
    fmi3IntervalNotYetKnown = 0,
    fmi3IntervalUnchanged = 1,
    fmi3IntervalChanged = 2,
}

/// `fmi3LogMessageCallback`: `void logMessage(fmi3InstanceEnvironment, fmi3Status,
/// fmi3String category, fmi3String message)`; the message is plain text (no format).
pub type fmi3LogMessageCallback =
    unsafe extern "C" fn(fmi3InstanceEnvironment, fmi3Status, fmi3String, fmi3String);

/// `fmi3IntermediateUpdateCallback`: called by the FMU inside `fmi3DoStep`, with the time, whether
/// the importer may set inputs and get outputs, whether the internal step is final, whether the
/// FMU can return early; the importer writes whether it asks for an early return, and when.
pub type fmi3IntermediateUpdateCallback = unsafe extern "C" fn(
    fmi3InstanceEnvironment,
    fmi3Float64,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    fmi3Boolean,
    *mut fmi3Boolean,
    *mut fmi3Float64,
);

/// `fmi3ClockUpdateCallback` (Scheduled Execution, which is not provided)
pub type fmi3ClockUpdateCallback = unsafe extern "C" fn(fmi3InstanceEnvironment);
/// `fmi3LockPreemptionCallback` (Scheduled Execution, which is not provided)
pub type fmi3LockPreemptionCallback = unsafe extern "C" fn();
/// `fmi3UnlockPreemptionCallback` (Scheduled Execution, which is not provided)
pub type fmi3UnlockPreemptionCallback = unsafe extern "C" fn();
