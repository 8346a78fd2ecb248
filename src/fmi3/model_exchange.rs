//! The exported functions of FMI 3.0 Model Exchange only, each a thin translation into the
//! instance's Model Exchange calls (those of FMI 2.0 Model Exchange, `crate::fmi2`): the same
//! states, event indicators and mode decisions. Event mode and `fmi3UpdateDiscreteStates` are
//! shared with Co-Simulation ([`exports`](super::exports)).
//!
//! # Safety (all functions)
//! As in [`exports`](super::exports).

use super::component::{with_component, Component};
use super::states::{Func, State};
use super::types::*;
use crate::fmi2::component::{in_array, out_array};
use crate::instance::{FmuError, Instance, Report};

/// `fmi3EnterContinuousTimeMode`: → continuous-time mode.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    let body = |comp: &mut Component| {
        // (a state outside the mode's domain here is the importer's next step's event)
        comp.instance.me_accept();
        comp.state = State::ContinuousTimeMode;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            Func::EnterContinuousTimeMode,
            format_args!(""),
            body,
        )
    }
}

/// `fmi3CompletedIntegratorStep`: asks for event mode where the importer's step has left the
/// current mode's domain (as FMI 2.0's); never asks to stop.
#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    let func = Func::CompletedIntegratorStep;
    let body = |comp: &mut Component| {
        out_array(enterEventMode, 1, func, "enterEventMode")?;
        out_array(terminateSimulation, 1, func, "terminateSimulation")?;
        let event = comp.instance.me_accept();
        // SAFETY: both non-NULL and aligned (checked); FMI contract: they point to fmi3Booleans.
        unsafe {
            enterEventMode.write(event.into());
            terminateSimulation.write(fmi3False);
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("noSetFMUStatePriorToCurrentPoint={noSetFMUStatePriorToCurrentPoint}"),
            body,
        )
    }
}

/// `fmi3SetTime`: finite, and not before the time of the last event.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    let body = |comp: &mut Component| {
        comp.instance.me_set_time(time)?;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, Func::SetTime, format_args!("time={time}"), body) }
}

/// `fmi3SetContinuousStates`: `nContinuousStates` must be the model's number of continuous
/// states; finite values only.
#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    let func = Func::SetContinuousStates;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: the array has nContinuousStates elements (NULL checked there).
        let x = unsafe {
            in_array(
                continuousStates,
                nContinuousStates,
                func,
                "continuousStates[]",
            )
        }?;
        comp.instance.me_set_states(x)?;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("nContinuousStates={nContinuousStates}"),
            body,
        )
    }
}

/// The body of the functions that fill an array of the model's values at the current state.
///
/// # Safety
/// As the module doc: `out` has `n` elements.
unsafe fn get_array(
    instance: fmi3Instance,
    func: Func,
    arg: &'static str,
    out: *mut fmi3Float64,
    n: usize,
    fill: impl FnOnce(&mut Instance, &mut [f64]) -> Result<(), FmuError>,
) -> fmi3Status {
    let body = |comp: &mut Component| {
        out_array(out, n, func, arg)?;
        let mut values = vec![0.0; n];
        fill(&mut comp.instance, &mut values)?;
        for (i, v) in values.into_iter().enumerate() {
            // SAFETY: `out` is non-NULL and aligned (checked) and has n > i elements.
            unsafe { out.add(i).write(v) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!("n={n}"), body) }
}

/// `fmi3GetContinuousStateDerivatives`
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            instance,
            Func::GetContinuousStateDerivatives,
            "derivatives[]",
            derivatives,
            nContinuousStates,
            |i, out| i.me_derivatives(out),
        )
    }
}

/// `fmi3GetEventIndicators`: the event functions of the current mode, zero-free, then
/// constants 1 (FMI 2.0's).
#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            instance,
            Func::GetEventIndicators,
            "eventIndicators[]",
            eventIndicators,
            nEventIndicators,
            |i, out| i.me_indicators(out),
        )
    }
}

/// `fmi3GetContinuousStates`
#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            instance,
            Func::GetContinuousStates,
            "continuousStates[]",
            continuousStates,
            nContinuousStates,
            |i, out| i.me_get_states(out),
        )
    }
}

/// `fmi3GetNominalsOfContinuousStates`
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            instance,
            Func::GetNominalsOfContinuousStates,
            "nominals[]",
            nominals,
            nContinuousStates,
            |i, out| i.me_nominals(out),
        )
    }
}

/// The body of the two functions that report a count.
///
/// # Safety
/// As the module doc: `out` points to a writable `size_t`.
unsafe fn get_count(
    instance: fmi3Instance,
    func: Func,
    arg: &'static str,
    out: *mut usize,
    count: impl FnOnce(&Instance) -> usize,
) -> fmi3Status {
    let body = |comp: &mut Component| {
        out_array(out, 1, func, arg)?;
        let n = count(&comp.instance);
        // SAFETY: non-NULL and aligned (checked); FMI contract: writable.
        unsafe { out.write(n) };
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, func, format_args!(""), body) }
}

/// `fmi3GetNumberOfEventIndicators`: the model description's number of `<EventIndicator>`s.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_count(
            instance,
            Func::GetNumberOfEventIndicators,
            "nEventIndicators",
            nEventIndicators,
            Instance::indicator_count,
        )
    }
}

/// `fmi3GetNumberOfContinuousStates`: the model description's number of
/// `<ContinuousStateDerivative>`s.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_count(
            instance,
            Func::GetNumberOfContinuousStates,
            "nContinuousStates",
            nContinuousStates,
            Instance::state_count,
        )
    }
}
