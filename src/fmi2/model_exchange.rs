//! The 10 exported functions of FMI 2.0 Model Exchange (`fmi2FunctionTypes.h`), each a thin
//! translation into one [`Instance`](crate::instance::Instance) call inside [`with_component`],
//! like the Co-Simulation functions of [`exports`](super::exports). The state machine is the
//! rows of these functions in [`STATE_TABLE`](super::states::STATE_TABLE).
//!
//! # Safety (all functions)
//! As in [`exports`](super::exports): `c` is NULL or a live component; every array argument is
//! NULL or has the number of elements given with it; pointer arguments point to writable
//! values of their type. NULL arrays with a count > 0 and NULL result pointers are rejected with
//! `fmi2Error`.

use super::component::{in_array, out_array, with_component, Component};
use super::states::{Func, State};
use super::types::*;
use crate::instance::{FmuError, Instance, Report};

/// `fmi2EnterEventMode`: → eventMode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.instance.me_enter_event_mode();
        comp.state = State::EventMode;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::EnterEventMode, format_args!(""), body) }
}

/// `fmi2NewDiscreteStates`: the mode decision at this instant (see
/// `Instance::me_new_discrete_states`); no time events, the simulation never asks to stop.
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    let func = Func::NewDiscreteStates;
    let body = |comp: &mut Component| {
        out_array(eventInfo, 1, func, "eventInfo")?;
        let info = comp.instance.me_new_discrete_states()?;
        let out = fmi2EventInfo {
            newDiscreteStatesNeeded: info.new_discrete_states_needed.into(),
            terminateSimulation: fmi2False,
            nominalsOfContinuousStatesChanged: fmi2False,
            valuesOfContinuousStatesChanged: info.values_of_continuous_states_changed.into(),
            nextEventTimeDefined: fmi2False,
            nextEventTime: 0.0,
        };
        // SAFETY: non-NULL and aligned (checked); FMI contract: points to an fmi2EventInfo.
        unsafe { eventInfo.write(out) };
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("eventInfo={eventInfo:p}"), body) }
}

/// `fmi2EnterContinuousTimeMode`: → continuousTimeMode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    let body = |comp: &mut Component| {
        // (a state outside the mode's domain here is the master's next step's event)
        comp.instance.me_accept();
        comp.state = State::ContinuousTimeMode;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::EnterContinuousTimeMode, format_args!(""), body) }
}

/// `fmi2CompletedIntegratorStep`: asks for event mode where the master's step has left the
/// current mode's domain (an event indicator at or below zero, which a master that compares the
/// indicators only between steps may not have looked at, or a stuck group moved off its rest,
/// which no indicator shows); never asks to stop.
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    let func = Func::CompletedIntegratorStep;
    let body = |comp: &mut Component| {
        out_array(enterEventMode, 1, func, "enterEventMode")?;
        out_array(terminateSimulation, 1, func, "terminateSimulation")?;
        let event = comp.instance.me_accept();
        // SAFETY: both non-NULL and aligned (checked); FMI contract: they point to fmi2Booleans.
        unsafe {
            enterEventMode.write(event.into());
            terminateSimulation.write(fmi2False);
        }
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe {
        with_component(
            c,
            func,
            format_args!("noSetFMUStatePriorToCurrentPoint={noSetFMUStatePriorToCurrentPoint}"),
            body,
        )
    }
}

/// `fmi2SetTime`
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    let body = |comp: &mut Component| {
        comp.instance.me_set_time(time)?;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, Func::SetTime, format_args!("time={time}"), body) }
}

/// `fmi2SetContinuousStates`: `nx` must be the model's numberOfContinuousStates.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    let func = Func::SetContinuousStates;
    let body = |comp: &mut Component| {
        // SAFETY: FMI contract: `x` has nx elements (NULL checked there).
        let x = unsafe { in_array(x, nx, func, "x[]") }?;
        comp.instance.me_set_states(x)?;
        Ok(Report::Ok)
    };
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("nx={nx}"), body) }
}

/// The body of the functions that fill an array of the model's values at the current state.
///
/// # Safety
/// As the module doc: `out` has `n` elements.
unsafe fn get_array(
    c: fmi2Component,
    func: Func,
    arg: &'static str,
    out: *mut fmi2Real,
    n: usize,
    fill: impl FnOnce(&mut Instance, &mut [f64]) -> Result<(), FmuError>,
) -> fmi2Status {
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
    // SAFETY: `c` per the FMI contract (module doc).
    unsafe { with_component(c, func, format_args!("n={n}"), body) }
}

/// `fmi2GetEventIndicators`: the event functions of the current mode, then constants 1.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            c,
            Func::GetEventIndicators,
            "eventIndicators[]",
            eventIndicators,
            ni,
            |i, out| i.me_indicators(out),
        )
    }
}

/// `fmi2GetContinuousStates`
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(c, Func::GetContinuousStates, "x[]", x, nx, |i, out| {
            i.me_get_states(out)
        })
    }
}

/// `fmi2GetDerivatives`
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            c,
            Func::GetDerivatives,
            "derivatives[]",
            derivatives,
            nx,
            |i, out| i.me_derivatives(out),
        )
    }
}

/// `fmi2GetNominalsOfContinuousStates`
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    // SAFETY: FMI contract (module doc).
    unsafe {
        get_array(
            c,
            Func::GetNominalsOfContinuousStates,
            "x_nominal[]",
            x_nominal,
            nx,
            |i, out| i.me_nominals(out),
        )
    }
}
