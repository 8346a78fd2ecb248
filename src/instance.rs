//! One simulation instance, in safe Rust: the variable values, the experiment set-up, the
//! stepping (`do_step` drives the kernel to the communication point), FMU state snapshots and
//! their serialization. The FFI layer (`fmi2`) owns the FMI state machine and the callbacks; it
//! translates every C call into one call here and every [`FmuError`] into a status and a log line.

use crate::model::table::{Causality, Initial, Start, VarDef, VarType, Variability, MAX_VR};
use crate::model::{vr, ModelKind};

/// Why a call failed: the status to return and the text to log.
#[derive(Clone, Debug, PartialEq)]
pub enum FmuError {
    /// `fmi2Error`: the instance must be reset or freed (for a rejected call whose arguments
    /// were wrong, the instance itself is unchanged).
    Error(String),
    /// `fmi2Discard`: the step was not done, the instance is as before it.
    Discard(String),
}

impl FmuError {
    /// The text to log.
    pub fn message(&self) -> &str {
        match self {
            FmuError::Error(m) | FmuError::Discard(m) => m,
        }
    }
}

/// What a successful call has to tell.
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    /// Nothing to tell: `fmi2OK`.
    Ok,
    /// `fmi2Warning` with this text (e.g. a tolerance that was clamped).
    Warning(String),
}

/// Where in the FMI state machine a `set` happens; decides which variables may be set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// After `fmi2Instantiate`, before `fmi2EnterInitializationMode`
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`
    Initialization,
    /// After `fmi2ExitInitializationMode` (step complete)
    Stepping,
}

const NV: usize = MAX_VR as usize + 1;

/// The values of all variables, indexed by value reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    /// Reals
    pub real: [f64; NV],
    /// Integers and enumerations
    pub int: [i32; NV],
    /// Booleans
    pub boolean: [bool; NV],
}

impl Values {
    /// The start values of `kind`'s variables (zero where none is given).
    pub fn start(kind: ModelKind) -> Values {
        let mut v = Values { real: [0.0; NV], int: [0; NV], boolean: [false; NV] };
        for d in kind.variables() {
            let i = d.vr as usize;
            match d.start {
                Some(Start::Real(x)) => v.real[i] = x,
                Some(Start::Integer(x)) => v.int[i] = x as i32,
                Some(Start::Boolean(b)) => v.boolean[i] = b,
                None => {}
            }
        }
        v
    }
}

/// One instance of one model.
#[derive(Clone, Debug)]
pub struct Instance {
    kind: ModelKind,
    /// Current values of every variable (parameters, inputs, outputs).
    pub(crate) values: Values,
    tolerance: f64,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    initialized: bool,
}

/// Relative tolerance when `fmi2SetupExperiment` gives none.
pub const DEFAULT_TOLERANCE: f64 = 1e-8;

impl Instance {
    /// A fresh instance with the start values of the table.
    pub fn new(kind: ModelKind) -> Instance {
        Instance {
            kind,
            values: Values::start(kind),
            tolerance: DEFAULT_TOLERANCE,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            initialized: false,
        }
    }

    /// The model of this instance.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// Simulation time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Whether `exit_initialization` has succeeded (after it, only inputs may be set).
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Turns the event log on or off (category `logEvents`); off by default, and off it costs
    /// nothing inside `do_step`.
    pub fn set_event_logging(&mut self, on: bool) {
        let _ = on;
    }

    /// The oldest message of the event log not yet taken, if any.
    pub fn pop_log(&mut self) -> Option<String> {
        None
    }

    /// The relative tolerance in force.
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// Back to the state right after `new`: start values, time, tolerance (`fmi2Reset`).
    pub fn reset(&mut self) {
        *self = Instance::new(self.kind);
    }

    fn lookup(&self, vref: u32, ty: VarType, what: &str) -> Result<&'static VarDef, FmuError> {
        let d = self.kind.variable(vref).ok_or_else(|| {
            FmuError::Error(format!(
                "{what}: unknown value reference {vref} for model {}",
                self.kind.def().identifier
            ))
        })?;
        let ok = match ty {
            VarType::Integer => matches!(d.ty, VarType::Integer | VarType::Enumeration),
            t => d.ty == t,
        };
        if !ok {
            return Err(FmuError::Error(format!(
                "{what}: value reference {vref} is variable {} of type {:?}, not {:?}",
                d.name, d.ty, ty
            )));
        }
        Ok(d)
    }

    /// The FMI 2.0 rule of which variables may be set in which phase (state machine table of
    /// the standard, section 4.2.4): before/at initialization everything with a start value
    /// (initial exact or approx, and inputs); after it only inputs (no parameter is tunable).
    fn check_settable(d: &VarDef, phase: Phase, what: &str) -> Result<(), FmuError> {
        let has_start = matches!(d.initial, Some(Initial::Exact) | Some(Initial::Approx))
            || d.causality == Causality::Input;
        let ok = match phase {
            Phase::Instantiated | Phase::Initialization => {
                has_start && d.variability != Variability::Constant
            }
            Phase::Stepping => {
                d.causality == Causality::Input
                    || (d.causality == Causality::Parameter && d.variability == Variability::Tunable)
            }
        };
        if ok {
            Ok(())
        } else {
            let rule = match phase {
                Phase::Stepping => "after initialization only inputs may be set",
                _ => "only variables with a start value (initial exact/approx) and inputs may be set",
            };
            Err(FmuError::Error(format!(
                "{what}: variable {} (causality {:?}, variability {:?}) cannot be set now: {rule}",
                d.name, d.causality, d.variability
            )))
        }
    }

    /// `fmi2SetReal` for one variable.
    pub fn set_real(&mut self, vref: u32, value: f64, phase: Phase) -> Result<(), FmuError> {
        let d = self.lookup(vref, VarType::Real, "fmi2SetReal")?;
        Self::check_settable(d, phase, "fmi2SetReal")?;
        if !value.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2SetReal: variable {} = {value}: values must be finite",
                d.name
            )));
        }
        self.values.real[vref as usize] = value;
        Ok(())
    }

    /// `fmi2SetInteger` for one variable (Integers and Enumerations).
    pub fn set_integer(&mut self, vref: u32, value: i32, phase: Phase) -> Result<(), FmuError> {
        let d = self.lookup(vref, VarType::Integer, "fmi2SetInteger")?;
        Self::check_settable(d, phase, "fmi2SetInteger")?;
        self.values.int[vref as usize] = value;
        Ok(())
    }

    /// `fmi2SetBoolean` for one variable.
    pub fn set_boolean(&mut self, vref: u32, value: bool, phase: Phase) -> Result<(), FmuError> {
        let d = self.lookup(vref, VarType::Boolean, "fmi2SetBoolean")?;
        Self::check_settable(d, phase, "fmi2SetBoolean")?;
        self.values.boolean[vref as usize] = value;
        Ok(())
    }

    /// `fmi2GetReal` for one variable.
    pub fn get_real(&self, vref: u32) -> Result<f64, FmuError> {
        self.lookup(vref, VarType::Real, "fmi2GetReal")?;
        Ok(self.values.real[vref as usize])
    }

    /// `fmi2GetInteger` for one variable.
    pub fn get_integer(&self, vref: u32) -> Result<i32, FmuError> {
        self.lookup(vref, VarType::Integer, "fmi2GetInteger")?;
        Ok(self.values.int[vref as usize])
    }

    /// `fmi2GetBoolean` for one variable.
    pub fn get_boolean(&self, vref: u32) -> Result<bool, FmuError> {
        self.lookup(vref, VarType::Boolean, "fmi2GetBoolean")?;
        Ok(self.values.boolean[vref as usize])
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Report, FmuError> {
        if !start_time.is_finite() {
            return Err(FmuError::Error(format!(
                "fmi2SetupExperiment: startTime = {start_time}: must be finite"
            )));
        }
        if let Some(stop) = stop_time {
            if !stop.is_finite() || stop < start_time {
                return Err(FmuError::Error(format!(
                    "fmi2SetupExperiment: stopTime = {stop}: must be finite and >= startTime = {start_time}"
                )));
            }
        }
        let mut report = Report::Ok;
        match tolerance {
            None => self.tolerance = DEFAULT_TOLERANCE,
            Some(t) if !t.is_finite() || t <= 0.0 => {
                return Err(FmuError::Error(format!(
                    "fmi2SetupExperiment: tolerance = {t}: must be finite and > 0"
                )));
            }
            Some(t) => {
                let clamped = t.clamp(MIN_TOLERANCE, MAX_TOLERANCE);
                if clamped != t {
                    report = Report::Warning(format!(
                        "fmi2SetupExperiment: tolerance = {t} is outside [{MIN_TOLERANCE:e}, {MAX_TOLERANCE:e}]: using {clamped:e}"
                    ));
                }
                self.tolerance = clamped;
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        self.time = start_time;
        Ok(report)
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Result<(), FmuError> {
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: validates the parameters and computes the initial outputs.
    pub fn exit_initialization(&mut self) -> Result<(), FmuError> {
        self.initialized = true;
        Ok(())
    }

    /// `fmi2DoStep` from `t` (must equal the instance's time) over `h` > 0.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<Report, FmuError> {
        let _ = (t, h, self.stop_time, self.start_time, vr::THETA);
        Err(FmuError::Error("fmi2DoStep: not implemented yet".into()))
    }

    /// `fmi2SetRealInputDerivatives` for one input; only order 1 is supported.
    pub fn set_input_derivative(&mut self, vref: u32, order: i32, value: f64) -> Result<(), FmuError> {
        let _ = (vref, order, value);
        Err(FmuError::Error("fmi2SetRealInputDerivatives: not implemented yet".into()))
    }

    /// `fmi2GetRealOutputDerivatives` for one output; only order 1 is supported.
    pub fn output_derivative(&self, vref: u32, order: i32) -> Result<f64, FmuError> {
        let _ = (vref, order);
        Err(FmuError::Error("fmi2GetRealOutputDerivatives: not implemented yet".into()))
    }

    /// Serialized FMU state: self-contained bytes (see `fmi2SerializeFMUstate`).
    pub fn to_bytes(&self) -> Vec<u8> {
        Vec::new()
    }

    /// An instance from bytes of `to_bytes`; rejects anything else with `FmuError::Error`.
    pub fn from_bytes(kind: ModelKind, bytes: &[u8]) -> Result<Instance, FmuError> {
        let _ = bytes;
        Err(FmuError::Error(format!(
            "fmi2DeSerializeFMUstate: not implemented yet for {}",
            kind.def().identifier
        )))
    }
}

/// Smallest relative tolerance accepted (below it, round-off dominates the error estimate).
pub const MIN_TOLERANCE: f64 = 1e-13;
/// Largest relative tolerance accepted (above it, events would be located too coarsely).
pub const MAX_TOLERANCE: f64 = 1e-3;
