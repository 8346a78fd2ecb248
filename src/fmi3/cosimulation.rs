//! The exported functions of FMI 3.0 Co-Simulation only: `fmi3EnterStepMode`,
//! `fmi3GetOutputDerivatives` and `fmi3DoStep`.
//!
//! # `fmi3DoStep`
//!
//! The step runs in segments (`crate::instance::Step3`): the instance stops after each accepted
//! integrator step and each event that changed the mode where the importer gave an
//! intermediate-update callback, and after each such event where it uses event mode and allows
//! early return. Each segment is one entry into the component ([`enter`]); between two segments
//! no reference to the component is held, the instance is in intermediate update mode, and the
//! importer's callback is called with
//!
//! - `intermediateUpdateTime`: the time of the state (the outputs are those there);
//! - `intermediateVariableSetRequested`: true where the importer named an input among its
//!   `requiredIntermediateVariables` (it may set those inputs; from this time on the step goes
//!   on with the new values held, as a new communication step would start there);
//! - `intermediateVariableGetAllowed`, `intermediateStepFinished`: always true (every pause is
//!   at an accepted state);
//! - `canReturnEarly`: `earlyReturnAllowed`. An early return the importer asks for ends the step
//!   at the requested time if that lies ahead (the step integrates up to it and stops there),
//!   or at the current state if it does not.
//!
//! With event mode used and early return allowed, every event that changed the mode ends the
//! step at the event's time with `eventHandlingNeeded = earlyReturn = true` (after the
//! intermediate update of that event, if there is a callback). With event mode but without
//! early return, the step cannot stop at an event: it decides every event inside the step as
//! FMI 2.0's does and never sets `eventHandlingNeeded`. With early return allowed and
//! no event mode, the FMU returns early only where the importer asks, or where the work limit
//! `max_steps` is reached (`fmi3Warning` naming it, `lastSuccessfulTime` the time reached);
//! without early return, the work limit discards the step (`fmi3Discard`, the FMU as before the
//! call). Without any of these, the step is FMI 2.0's `fmi2DoStep`, to the bit.
//!
//! The messages of all segments are handed to the logger when the step is over (and those of
//! the calls the callback makes, when each of them is over).
//!
//! # Safety (all functions)
//! As in [`exports`](super::exports).

use super::component::{deliver, enter, with_component, Component};
use super::exports::{error, intermediate_access, new_update};
use super::states::{Func, State};
use super::types::*;
use crate::fmi2::component::{in_array, out_array};
use crate::instance::{FmuError, Report, Segment, StepEnd, StepOptions};
use leadscrew_models::table::Causality;

/// `fmi3EnterStepMode`: event mode → step mode.
#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
    let body = |comp: &mut Component| {
        comp.state = State::StepMode;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe { with_component(instance, Func::EnterStepMode, format_args!(""), body) }
}

/// `fmi3GetOutputDerivatives`: first-order derivatives of the continuous outputs
/// (`maxOutputDerivativeOrder = 1`) at the current communication point, as FMI 2.0's
/// `fmi2GetRealOutputDerivatives`; in intermediate update mode, of the intermediate variables.
#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    orders: *const fmi3Int32,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    let func = Func::GetOutputDerivatives;
    let body = |comp: &mut Component| {
        if nValues != nValueReferences {
            return Err(error(
                func,
                format!(
                    "nValues = {nValues}, but the {nValueReferences} value references are of scalar variables: nValues must be {nValueReferences}"
                ),
            ));
        }
        // SAFETY: FMI contract: both arrays have nValueReferences elements (NULL checked there).
        let (vrs, ks) = unsafe {
            (
                in_array(valueReferences, nValueReferences, func, "valueReferences[]")?,
                in_array(orders, nValueReferences, func, "orders[]")?,
            )
        };
        out_array(values, nValueReferences, func, "values[]")?;
        for (i, (&r, &k)) in vrs.iter().zip(ks).enumerate() {
            intermediate_access(comp, func, r, false)?;
            let x = comp.instance.output_derivative(r, k)?;
            // SAFETY: `values` is non-NULL and aligned (checked) and has > i elements.
            unsafe { values.add(i).write(x) };
        }
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc).
    unsafe {
        with_component(
            instance,
            func,
            format_args!("nValueReferences={nValueReferences}, nValues={nValues}"),
            body,
        )
    }
}

/// What the last segment of a step left to do.
enum Next {
    /// Call the intermediate-update callback at time `t`
    Update(f64),
    /// The step is over
    Done,
}

/// The result pointers of `fmi3DoStep`.
#[derive(Clone, Copy)]
struct Results {
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
}

impl Results {
    fn check(&self, func: Func) -> Result<(), FmuError> {
        out_array(self.event_handling_needed, 1, func, "eventHandlingNeeded")?;
        out_array(self.terminate_simulation, 1, func, "terminateSimulation")?;
        out_array(self.early_return, 1, func, "earlyReturn")?;
        out_array(self.last_successful_time, 1, func, "lastSuccessfulTime")
    }

    /// # Safety
    /// [`Results::check`] has passed; by the FMI contract the pointers point to writable values.
    unsafe fn write(&self, end: &StepEnd) {
        // SAFETY: non-NULL and aligned (checked), writable (contract).
        unsafe {
            self.event_handling_needed.write(end.event.into());
            self.terminate_simulation.write(fmi3False);
            self.early_return.write(end.early.into());
            self.last_successful_time.write(end.t);
        }
    }
}

/// The body of one segment of a step: runs the step to its next stop and says what is next.
fn segment(comp: &mut Component, results: Results, next: &mut Next) -> Result<Report, FmuError> {
    let func = Func::DoStep;
    let Some(mut step) = comp.step.take() else {
        return Err(error(func, "no step in progress".into()));
    };
    let outcome = comp.instance.fmi3_run(&mut step);
    let time = comp.instance.time();
    match outcome {
        Ok(Segment::Intermediate { t, .. }) => {
            comp.step = Some(step);
            *next = Next::Update(t);
            Ok(Report::Ok)
        }
        Ok(Segment::Done(end)) => {
            // SAFETY: checked at the start of the step (`Results::check`).
            unsafe { results.write(&end) };
            Ok(end.report)
        }
        Err(e) => {
            let end = StepEnd {
                t: time,
                early: false,
                event: false,
                report: Report::Ok,
            };
            // SAFETY: as above.
            unsafe { results.write(&end) };
            Err(e)
        }
    }
}

/// `fmi3DoStep` (see the module doc).
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    let func = Func::DoStep;
    let results = Results {
        event_handling_needed: eventHandlingNeeded,
        terminate_simulation: terminateSimulation,
        early_return: earlyReturn,
        last_successful_time: lastSuccessfulTime,
    };
    let mut callback = None;
    let mut set_requested = false;
    let mut can_return_early = false;
    let mut began = false;
    let begin = |comp: &mut Component| {
        results.check(func)?;
        let options = StepOptions {
            event_returns: comp.cs.event_mode_used && comp.cs.early_return_allowed,
            intermediate: comp.cs.intermediate_update.is_some(),
            early_return_allowed: comp.cs.early_return_allowed,
        };
        let kind = comp.instance.kind();
        set_requested = comp.cs.required.iter().any(|&r| {
            kind.variable_fmi3(r)
                .is_some_and(|d| d.causality == Causality::Input)
        });
        can_return_early = comp.cs.early_return_allowed;
        callback = comp.cs.intermediate_update;
        let step = comp.instance.fmi3_begin_step(
            currentCommunicationPoint,
            communicationStepSize,
            options,
        )?;
        comp.step = Some(step);
        began = true;
        Ok(Report::Ok)
    };
    // SAFETY: `instance` per the FMI contract (module doc); no delivery until the step is over.
    let mut status = unsafe {
        enter(instance, func, Some(format_args!(
            "currentCommunicationPoint={currentCommunicationPoint}, communicationStepSize={communicationStepSize}, noSetFMUStatePriorToCurrentPoint={noSetFMUStatePriorToCurrentPoint}"
        )), false, begin)
    };
    while status != fmi3Status::fmi3Error {
        let mut next = Next::Done;
        // SAFETY: as above.
        status = unsafe {
            enter(instance, func, None, false, |c| {
                segment(c, results, &mut next)
            })
        };
        let Next::Update(t) = next else {
            break;
        };
        let Some(update) = callback else {
            break;
        };
        // SAFETY: as above; the callback is called with no reference to the component held.
        let env = match unsafe { Component::from_ptr(instance) } {
            Some(comp) => {
                comp.state = State::IntermediateUpdateMode;
                comp.update = Some(new_update(true, set_requested));
                comp.logger.environment()
            }
            None => return fmi3Status::fmi3Error,
        };
        let mut requested: fmi3Boolean = fmi3False;
        let mut at: fmi3Float64 = t;
        // SAFETY: the importer's callback, with its environment and two writable locals.
        unsafe {
            update(
                env,
                t,
                set_requested.into(),
                fmi3True,
                fmi3True,
                can_return_early.into(),
                &mut requested,
                &mut at,
            )
        };
        let after = |comp: &mut Component| {
            if comp.state != State::IntermediateUpdateMode {
                // (a call from the callback failed and terminated the instance)
                comp.step = None;
                return Err(error(
                    func,
                    "a call of the intermediate-update callback failed: the step ends with the instance terminated".into(),
                ));
            }
            comp.state = State::StepMode;
            let update = comp.update.take();
            let Some(mut step) = comp.step.take() else {
                return Err(error(func, "no step in progress".into()));
            };
            if update.is_some_and(|u| u.inputs_set) {
                comp.instance.fmi3_inputs_changed(&mut step);
            }
            if requested != fmi3False && can_return_early {
                if !at.is_finite() {
                    return Err(error(
                        func,
                        format!("the intermediate update asked to return early at earlyReturnTime = {at}, which is not a finite time"),
                    ));
                }
                comp.instance.fmi3_return_early(&mut step, at);
            }
            comp.step = Some(step);
            Ok(Report::Ok)
        };
        // SAFETY: as above.
        status = unsafe { enter(instance, func, None, false, after) };
    }
    // SAFETY: as above: the component is live, no reference is held. A component the step
    // has terminated is still live (only fmi3FreeInstance frees it, refused during the step).
    if let Some(comp) = unsafe { Component::from_ptr(instance) } {
        if began {
            comp.step = None;
        }
        if !comp.delivering {
            let p: *mut Component = comp;
            // SAFETY: `p` is the live component; `comp` is not used after this line.
            let _ =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { deliver(p) }));
        }
    }
    status
}
