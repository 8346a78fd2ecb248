//! Renders, from the variable table (the one source of truth, `crates/models/models.toml` via
//! its build script), the two generated files of each FMU:
//!
//! - [`render`]: `modelDescription.xml` (FMI 2.0 Co-Simulation and Model Exchange), with the metadata (author,
//!   version, copyright, licence), the unit definitions ([`base_unit`] knows the SI exponents of
//!   every unit the table uses, [`presentation`] the quantity and display unit of each), the log
//!   categories, the default experiment, the variables in table order (with their bounds) and the
//!   model structure (outputs and initial unknowns by the FMI 2.0 rules, with their
//!   dependencies: [`initial_unknown_dependencies`]);
//! - [`render_fmi3`]: the FMI 3.0 `modelDescription.xml` from the same table ([`fmi3`]);
//! - [`render_documentation`]: `documentation/index.html`, a self-contained page with the
//!   physics of the model (the book's equations with their numbers, the corrections of known
//!   misprints) and a table of every variable, generated from [`VARIABLES`].
//!
//! The XML is written here, in Rust. The page is rendered from the templates in
//! `packaging/templates/` (the page, and one template per model with its own prose, chosen by
//! an exhaustive `match` so that a new model cannot be packaged without its documentation): see
//! [`documentation`]. The templates are static, trusted HTML; everything that comes from the
//! table is escaped.
//!
//! The packaging step (`packaging/`) calls these functions; `tests/model_description.rs` reads the
//! packaged XML back and checks it against the table independently of this code.
//!
//! [`VARIABLES`]: leadscrew_models::table::VARIABLES

use leadscrew_models::table::{
    Causality, Initial, SelectorDef, Start, VarDef, Variability, LOG_CATEGORIES, SELECTORS,
};
use leadscrew_models::ModelKind;
use std::collections::BTreeSet;
use std::fmt::Write as _;

mod cycle;
pub mod documentation;
pub mod fmi3;
mod schematic;
pub use cycle::{breakaway_torque, cycle_svg};
pub use documentation::{model_template, render_documentation};
pub use fmi3::{documentation_fmi3, render_fmi3};
pub use schematic::schematic;

/// The `generationTool` attribute: the crate name and version.
pub const GENERATION_TOOL: &str = concat!("leadscrew-fmu ", env!("CARGO_PKG_VERSION"));

/// The attributes of `<CoSimulation>` besides `modelIdentifier`, in the order written.
pub const CO_SIMULATION_FLAGS: &[(&str, &str)] = &[
    ("needsExecutionTool", "false"),
    ("canHandleVariableCommunicationStepSize", "true"),
    ("canInterpolateInputs", "true"),
    ("maxOutputDerivativeOrder", "1"),
    ("canRunAsynchronuously", "false"),
    ("canBeInstantiatedOnlyOncePerProcess", "false"),
    ("canNotUseMemoryManagementFunctions", "true"),
    ("canGetAndSetFMUstate", "true"),
    ("canSerializeFMUstate", "true"),
    ("providesDirectionalDerivative", "false"),
];

/// The attributes of `<ModelExchange>` besides `modelIdentifier`, in the order written.
pub const MODEL_EXCHANGE_FLAGS: &[(&str, &str)] = &[
    // every event is a state event; fmi2CompletedIntegratorStep stores the indicators and asks
    // for event mode where the master's step left the mode's domain
    ("needsExecutionTool", "false"),
    ("completedIntegratorStepNotNeeded", "false"),
    ("canBeInstantiatedOnlyOncePerProcess", "false"),
    ("canNotUseMemoryManagementFunctions", "true"),
    ("canGetAndSetFMUstate", "true"),
    ("canSerializeFMUstate", "true"),
    ("providesDirectionalDerivative", "false"),
];

/// The continuous states of the model (Model Exchange) as 1-based indices of (state, derivative)
/// in `<ModelVariables>`, in the order of the state vector (`<Derivatives>`).
pub fn state_indices(kind: ModelKind) -> Vec<(usize, usize)> {
    let vars = model_variables(kind);
    let index = |vr: u32| vars.iter().position(|v| v.vr == vr).map(|i| i + 1);
    leadscrew_models::model_exchange::states(kind)
        .iter()
        .filter_map(|s| Some((index(s.state)?, index(s.derivative)?)))
        .collect()
}

/// The attributes of `<DefaultExperiment>`, in the order written: the stick-slip scenario of
/// the inputs' start values (omega_in = 2 rad/s against F_load = -50 N), 50 ms with a
/// communication step of 10 µs, which resolves each stick-slip cycle (about 1.5 ms in the basic
/// model) by some 150 points.
pub const DEFAULT_EXPERIMENT: &[(&str, &str)] = &[
    ("startTime", "0"),
    ("stopTime", "0.05"),
    ("tolerance", "1e-8"),
    ("stepSize", "1e-5"),
];

/// The author of the models (the `author` attribute).
pub const AUTHOR: &str = "The leadscrew-fmu authors";

/// The `copyright` attribute.
pub const COPYRIGHT: &str = "Copyright (c) 2026 The leadscrew-fmu authors";

/// The `license` attribute: the workspace's licence (Cargo.toml), whose text is `LICENSE`.
pub const LICENSE: &str = env!("CARGO_PKG_LICENSE");

/// How a unit is presented to users: its physical quantity (`quantity`, the Modelica names) and
/// the unit a tool should display its values in. A display value is `factor` × the SI value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Presentation {
    /// The `quantity` attribute of the variables in this unit, if it names one
    pub quantity: Option<&'static str>,
    /// The display unit (`<DisplayUnit name factor>`, the variables' `displayUnit`), if any
    pub display: Option<Display>,
}

/// A display unit: its name and the factor from the SI value (display value = factor × SI).
pub type Display = (&'static str, f64);

/// The quantity and display unit of every unit the table uses: angles in degrees, angular
/// speeds in rpm, the nut's (and every other) length in mm and its speed in mm/s.
const PRESENTATIONS: &[(&str, Option<&str>, Option<Display>)] = &[
    ("1", None, None),
    ("J", Some("Energy"), None),
    ("N", Some("Force"), None),
    ("N.m", Some("Torque"), None),
    ("N.m.s/rad", Some("RotationalDampingConstant"), None),
    ("N.m/rad", Some("RotationalSpringConstant"), None),
    ("N.s/m", Some("TranslationalDampingConstant"), None),
    ("N/m", Some("TranslationalSpringConstant"), None),
    ("W", Some("Power"), None),
    ("kg", Some("Mass"), None),
    ("kg.m2", Some("MomentOfInertia"), None),
    ("m", Some("Length"), Some(("mm", 1e3))),
    ("m/s", Some("Velocity"), Some(("mm/s", 1e3))),
    ("m/s2", Some("Acceleration"), None),
    (
        "rad",
        Some("Angle"),
        Some(("deg", 180.0 / std::f64::consts::PI)),
    ),
    (
        "rad/s",
        Some("AngularVelocity"),
        Some(("rpm", 30.0 / std::f64::consts::PI)),
    ),
    ("rad/s2", Some("AngularAcceleration"), None),
    // the independent time of FMI 3.0
    ("s", Some("Time"), None),
    // the viscous slope of the friction coefficient (μ per m/s): no quantity of its own
    ("s/m", None, None),
];

/// The presentation of `unit`, `None` for a unit not in the list (a unit test checks that every
/// unit of the table is).
pub fn presentation(unit: &str) -> Option<Presentation> {
    PRESENTATIONS
        .iter()
        .find(|(u, _, _)| *u == unit)
        .map(|&(_, quantity, display)| Presentation { quantity, display })
}

/// Exponents of the SI base units (and of `rad`) of a unit, as in FMI's `<BaseUnit>`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BaseUnit {
    /// kilogram
    pub kg: i32,
    /// metre
    pub m: i32,
    /// second
    pub s: i32,
    /// ampere
    pub a: i32,
    /// kelvin
    pub k: i32,
    /// mole
    pub mol: i32,
    /// candela
    pub cd: i32,
    /// radian
    pub rad: i32,
}

impl BaseUnit {
    const fn new(kg: i32, m: i32, s: i32, rad: i32) -> BaseUnit {
        BaseUnit {
            kg,
            m,
            s,
            a: 0,
            k: 0,
            mol: 0,
            cd: 0,
            rad,
        }
    }

    fn add(self, o: BaseUnit, times: i32) -> BaseUnit {
        BaseUnit {
            kg: self.kg + times * o.kg,
            m: self.m + times * o.m,
            s: self.s + times * o.s,
            a: self.a + times * o.a,
            k: self.k + times * o.k,
            mol: self.mol + times * o.mol,
            cd: self.cd + times * o.cd,
            rad: self.rad + times * o.rad,
        }
    }

    /// The attributes of `<BaseUnit>` (only the non-zero exponents), in the schema's order.
    pub fn attributes(&self) -> Vec<(&'static str, i32)> {
        [
            ("kg", self.kg),
            ("m", self.m),
            ("s", self.s),
            ("A", self.a),
            ("K", self.k),
            ("mol", self.mol),
            ("cd", self.cd),
            ("rad", self.rad),
        ]
        .into_iter()
        .filter(|(_, e)| *e != 0)
        .collect()
    }
}

/// The unit symbols [`base_unit`] understands.
const SYMBOLS: &[(&str, BaseUnit)] = &[
    ("kg", BaseUnit::new(1, 0, 0, 0)),
    ("m", BaseUnit::new(0, 1, 0, 0)),
    ("s", BaseUnit::new(0, 0, 1, 0)),
    ("rad", BaseUnit::new(0, 0, 0, 1)),
    ("N", BaseUnit::new(1, 1, -2, 0)),
    ("J", BaseUnit::new(1, 2, -2, 0)),
    ("W", BaseUnit::new(1, 2, -3, 0)),
    ("Pa", BaseUnit::new(1, -1, -2, 0)),
    ("Hz", BaseUnit::new(0, 0, -1, 0)),
];

/// The SI exponents of a unit written in the Modelica/FMI syntax the table uses: factors joined
/// by `.`, at most one `/`, each factor a symbol with an optional integer exponent (`kg.m2`,
/// `N.m.s/rad`, `m/s2`, `1/s`), or `1` for a dimensionless quantity. `None` for anything else
/// (an unknown symbol, a scaled unit such as `mm`).
pub fn base_unit(unit: &str) -> Option<BaseUnit> {
    let (num, den) = match unit.split_once('/') {
        Some((n, d)) => (n, Some(d)),
        None => (unit, None),
    };
    let mut total = factors(num)?;
    if let Some(d) = den {
        if d == "1" {
            return None;
        }
        total = total.add(factors(d)?, -1);
    }
    Some(total)
}

fn factors(s: &str) -> Option<BaseUnit> {
    if s == "1" {
        return Some(BaseUnit::default());
    }
    let mut total = BaseUnit::default();
    for f in s.split('.') {
        let split = f
            .find(|c: char| c.is_ascii_digit() || c == '-')
            .unwrap_or(f.len());
        let (sym, exp) = f.split_at(split);
        let exp: i32 = if exp.is_empty() { 1 } else { exp.parse().ok()? };
        let base = SYMBOLS.iter().find(|(name, _)| *name == sym)?.1;
        total = total.add(base, exp);
    }
    Some(total)
}

/// Escapes text for an XML (or HTML) attribute value or element content.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// A Real as an `xs:double` that reads back to the same value: the shortest round-trip form
/// (`0.005`, `2e-6`, `100000000.0`), `INF`, `-INF` or `NaN`.
pub fn xml_double(x: f64) -> String {
    if x.is_nan() {
        "NaN".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "INF" } else { "-INF" }.to_string()
    } else {
        format!("{x:?}")
    }
}

/// The `initial` in force: the given one, or the FMI 2.0 default for the combination of
/// causality and variability (`None` where `initial` is not allowed: inputs, independent).
pub fn effective_initial(v: &VarDef) -> Option<Initial> {
    if v.initial.is_some() {
        return v.initial;
    }
    match (v.causality, v.variability) {
        (Causality::Input | Causality::Independent, _) => None,
        (_, Variability::Constant) | (Causality::Parameter, _) => Some(Initial::Exact),
        _ => Some(Initial::Calculated),
    }
}

/// The model's variables in `<ModelVariables>` order (the table's); the index of a variable in
/// `<ModelStructure>` is its position here plus one.
pub fn model_variables(kind: ModelKind) -> Vec<&'static VarDef> {
    kind.variables().collect()
}

/// 1-based indices of the model's outputs (`<ModelStructure><Outputs>`).
pub fn output_indices(kind: ModelKind) -> Vec<usize> {
    model_variables(kind)
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect()
}

/// The knowns that output `v` depends on in Event and Continuous-Time Mode (FMI 2.0, 2.2.8):
/// every continuous state (the state indices of the model) and the inputs the table declares for
/// it (`depends`), as 1-based indices, ascending. One declaration serves both interfaces: in
/// Model Exchange an output is a function of the states and of those inputs at the same instant;
/// in Co-Simulation the outputs change only in fmi2DoStep, so the inputs it lists are a
/// dependency a master may assume without one being there (it orders its calls, or iterates a
/// loop once more), never one it misses.
pub fn output_dependencies(kind: ModelKind, v: &VarDef) -> Vec<usize> {
    let vars = model_variables(kind);
    let mut deps: BTreeSet<usize> = state_indices(kind).into_iter().map(|(s, _)| s).collect();
    for vr in v.depends {
        if let Some(i) = vars.iter().position(|u| u.vr == *vr) {
            deps.insert(i + 1);
        }
    }
    deps.into_iter().collect()
}

/// The knowns of Initialization Mode (FMI 2.0, 2.2.8: the inputs and the variables with initial
/// `exact`) that the initial unknowns depend on, as 1-based indices, ascending: every known but
/// the work limit `max_steps`, which the initial outputs do not read. (`omega_in` is the initial
/// `omega_motor` of the speed drive, and the rotor's start speed in the torque drive.)
/// `tests/model_structure.rs` perturbs every known and checks that no other one moves an
/// initial unknown.
pub fn initial_unknown_dependencies(kind: ModelKind) -> Vec<usize> {
    model_variables(kind)
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            let known = v.causality == Causality::Input
                || (v.causality != Causality::Independent
                    && effective_initial(v) == Some(Initial::Exact));
            known && v.name != "max_steps"
        })
        .map(|(i, _)| i + 1)
        .collect()
}

/// 1-based indices of the initial unknowns (`<ModelStructure><InitialUnknowns>`), ascending
/// (FMI 2.0, 2.2.8): the outputs with initial `approx` or `calculated`, the calculated
/// parameters, and (Model Exchange) the continuous states and state derivatives with initial
/// `approx` or `calculated`.
pub fn initial_unknown_indices(kind: ModelKind) -> Vec<usize> {
    let of_states: BTreeSet<usize> = state_indices(kind)
        .into_iter()
        .flat_map(|(s, d)| [s, d])
        .collect();
    model_variables(kind)
        .iter()
        .enumerate()
        .filter(|(i, v)| match v.causality {
            _ if of_states.contains(&(i + 1)) => matches!(
                effective_initial(v),
                Some(Initial::Approx | Initial::Calculated)
            ),
            Causality::Output => {
                matches!(
                    effective_initial(v),
                    Some(Initial::Approx | Initial::Calculated)
                )
            }
            Causality::CalculatedParameter => true,
            _ => false,
        })
        .map(|(i, _)| i + 1)
        .collect()
}

/// The units the model's variables use, sorted.
pub fn units(kind: ModelKind) -> Vec<&'static str> {
    kind.variables()
        .filter_map(|v| v.unit)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect()
}

/// The selectors the model's variables use, in table order.
pub fn selectors(kind: ModelKind) -> Vec<&'static SelectorDef> {
    SELECTORS
        .iter()
        .filter(|e| kind.variables().any(|v| v.selector == Some(e.name)))
        .collect()
}

fn start_text(s: Start) -> String {
    match s {
        Start::Real(x) => xml_double(x),
        Start::Integer(i) => i.to_string(),
        Start::Boolean(b) => b.to_string(),
    }
}

/// The complete `modelDescription.xml` of the model.
pub fn render(kind: ModelKind) -> String {
    let def = kind.def();
    let vars = model_variables(kind);
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str("<fmiModelDescription\n");
    let _ = writeln!(x, "  fmiVersion=\"2.0\"");
    let _ = writeln!(x, "  modelName=\"{}\"", escape(def.identifier));
    let _ = writeln!(x, "  guid=\"{}\"", escape(def.guid));
    let _ = writeln!(x, "  description=\"{}\"", escape(def.title));
    let _ = writeln!(x, "  author=\"{}\"", escape(AUTHOR));
    let _ = writeln!(x, "  version=\"{}\"", escape(env!("CARGO_PKG_VERSION")));
    let _ = writeln!(x, "  copyright=\"{}\"", escape(COPYRIGHT));
    let _ = writeln!(x, "  license=\"{}\"", escape(LICENSE));
    let _ = writeln!(x, "  generationTool=\"{}\"", escape(GENERATION_TOOL));
    let _ = writeln!(x, "  variableNamingConvention=\"flat\"");
    let _ = writeln!(
        x,
        "  numberOfEventIndicators=\"{}\">",
        leadscrew_models::model_exchange::EVENT_INDICATORS
    );

    let _ = write!(
        x,
        "\n  <ModelExchange\n    modelIdentifier=\"{}\"",
        escape(def.identifier)
    );
    for (name, value) in MODEL_EXCHANGE_FLAGS {
        let _ = write!(x, "\n    {name}=\"{value}\"");
    }
    x.push_str("/>\n");

    let _ = write!(
        x,
        "\n  <CoSimulation\n    modelIdentifier=\"{}\"",
        escape(def.identifier)
    );
    for (name, value) in CO_SIMULATION_FLAGS {
        let _ = write!(x, "\n    {name}=\"{value}\"");
    }
    x.push_str("/>\n");

    unit_categories_experiment(&mut x, units(kind));

    let states = state_indices(kind);
    x.push_str("\n  <ModelVariables>\n");
    for (i, v) in vars.iter().enumerate() {
        let _ = writeln!(x, "    <!-- {} -->", i + 1);
        let _ = write!(
            x,
            "    <ScalarVariable\n      name=\"{}\"\n      valueReference=\"{}\"",
            escape(v.name),
            v.vr
        );
        if !v.description.is_empty() {
            let _ = write!(x, "\n      description=\"{}\"", escape(v.description));
        }
        let _ = write!(
            x,
            "\n      causality=\"{}\"\n      variability=\"{}\"",
            v.causality.name(),
            v.variability.name()
        );
        if let Some(init) = v.initial {
            let _ = write!(x, "\n      initial=\"{}\"", init.name());
        }
        x.push_str(">\n      <");
        x.push_str(v.ty.name());
        let shown = v.unit.and_then(presentation);
        if let Some(q) = shown.and_then(|p| p.quantity) {
            let _ = write!(x, " quantity=\"{}\"", escape(q));
        }
        if let Some(u) = v.unit {
            let _ = write!(x, " unit=\"{}\"", escape(u));
        }
        if let Some((d, _)) = shown.and_then(|p| p.display) {
            let _ = write!(x, " displayUnit=\"{}\"", escape(d));
        }
        if let Some(s) = v.start {
            let _ = write!(x, " start=\"{}\"", escape(&start_text(s)));
        }
        if let Some(s) = v.min {
            let _ = write!(x, " min=\"{}\"", escape(&start_text(s)));
        }
        if let Some(s) = v.max {
            let _ = write!(x, " max=\"{}\"", escape(&start_text(s)));
        }
        if let Some((state, _)) = states.iter().find(|(_, d)| *d == i + 1) {
            let _ = write!(x, " derivative=\"{state}\"");
        }
        x.push_str("/>\n    </ScalarVariable>\n");
    }
    x.push_str("  </ModelVariables>\n");

    x.push_str("\n  <ModelStructure>\n");
    let outputs = output_indices(kind);
    if !outputs.is_empty() {
        x.push_str("    <Outputs>\n");
        let vars = model_variables(kind);
        for i in outputs {
            let deps: Vec<String> = output_dependencies(kind, vars[i - 1])
                .iter()
                .map(usize::to_string)
                .collect();
            let _ = writeln!(
                x,
                "      <Unknown index=\"{i}\" dependencies=\"{}\"/>",
                deps.join(" ")
            );
        }
        x.push_str("    </Outputs>\n");
    }
    if !states.is_empty() {
        x.push_str("    <Derivatives>\n");
        for (_, d) in &states {
            let _ = writeln!(x, "      <Unknown index=\"{d}\"/>");
        }
        x.push_str("    </Derivatives>\n");
    }
    let initial = initial_unknown_indices(kind);
    if !initial.is_empty() {
        x.push_str("    <InitialUnknowns>\n");
        let deps: Vec<String> = initial_unknown_dependencies(kind)
            .iter()
            .map(usize::to_string)
            .collect();
        let deps = deps.join(" ");
        for i in initial {
            let _ = writeln!(x, "      <Unknown index=\"{i}\" dependencies=\"{deps}\"/>");
        }
        x.push_str("    </InitialUnknowns>\n");
    }
    x.push_str("  </ModelStructure>\n\n</fmiModelDescription>\n");
    x
}

/// The `<UnitDefinitions>` of `units` (each with its SI base unit and display unit), the
/// `<LogCategories>` and the `<DefaultExperiment>`: the part of the model description that FMI
/// 2.0 and FMI 3.0 write alike.
pub(crate) fn unit_categories_experiment<'a>(
    x: &mut String,
    units: impl IntoIterator<Item = &'a str>,
) {
    let units: Vec<&str> = units.into_iter().collect();
    if !units.is_empty() {
        x.push_str("\n  <UnitDefinitions>\n");
        for u in units {
            match base_unit(u) {
                Some(b) => {
                    let _ = write!(x, "    <Unit name=\"{}\">\n      <BaseUnit", escape(u));
                    for (name, e) in b.attributes() {
                        let _ = write!(x, " {name}=\"{e}\"");
                    }
                    x.push_str("/>\n");
                    if let Some((name, factor)) = presentation(u).and_then(|p| p.display) {
                        let _ = writeln!(
                            x,
                            "      <DisplayUnit name=\"{}\" factor=\"{}\"/>",
                            escape(name),
                            xml_double(factor)
                        );
                    }
                    x.push_str("    </Unit>\n");
                }
                // Not reached with the units of the table (a unit test checks them all); an
                // undeclared unit would be worse than one without SI exponents.
                None => {
                    let _ = writeln!(x, "    <Unit name=\"{}\"/>", escape(u));
                }
            }
        }
        x.push_str("  </UnitDefinitions>\n");
    }

    x.push_str("\n  <LogCategories>\n");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            x,
            "    <Category name=\"{}\" description=\"{}\"/>",
            escape(name),
            escape(description)
        );
    }
    x.push_str("  </LogCategories>\n");

    x.push_str("\n  <DefaultExperiment");
    for (name, value) in DEFAULT_EXPERIMENT {
        let _ = write!(x, " {name}=\"{value}\"");
    }
    x.push_str("/>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use leadscrew_models::table::VARIABLES;

    #[test]
    fn every_unit_of_the_table_has_si_exponents() {
        for v in VARIABLES {
            if let Some(u) = v.unit {
                assert!(
                    base_unit(u).is_some(),
                    "unit {u} of {} is not understood",
                    v.name
                );
            }
        }
    }

    #[test]
    fn every_unit_of_the_table_has_a_presentation() {
        for v in VARIABLES {
            if let Some(u) = v.unit {
                assert!(presentation(u).is_some(), "unit {u} of {} has none", v.name);
            }
        }
    }

    #[test]
    fn display_factors() {
        // 1 rad = 57.29... deg; 1 rad/s = 60/(2 pi) rpm; 1 m = 1000 mm
        let f = |u: &str| presentation(u).and_then(|p| p.display).map(|d| d.1);
        assert_eq!(
            f("rad").map(|k| (k * std::f64::consts::PI - 180.0).abs() < 1e-12),
            Some(true)
        );
        assert_eq!(
            f("rad/s").map(|k| (k * 2.0 * std::f64::consts::PI - 60.0).abs() < 1e-12),
            Some(true)
        );
        assert_eq!(f("m"), Some(1000.0));
        assert_eq!(f("N"), None);
    }

    #[test]
    fn base_units() {
        assert_eq!(base_unit("1"), Some(BaseUnit::default()));
        assert_eq!(base_unit("N.m/rad"), Some(BaseUnit::new(1, 2, -2, -1)));
        assert_eq!(base_unit("N.m.s/rad"), Some(BaseUnit::new(1, 2, -1, -1)));
        assert_eq!(base_unit("kg.m2"), Some(BaseUnit::new(1, 2, 0, 0)));
        assert_eq!(base_unit("s/m"), Some(BaseUnit::new(0, -1, 1, 0)));
        assert_eq!(base_unit("m/s2"), Some(BaseUnit::new(0, 1, -2, 0)));
        assert_eq!(base_unit("1/s"), Some(BaseUnit::new(0, 0, -1, 0)));
        assert_eq!(base_unit("mm"), None);
        assert_eq!(base_unit("m/1"), None);
        assert_eq!(base_unit(""), None);
    }

    #[test]
    fn doubles_are_xs_double() {
        assert_eq!(xml_double(0.005), "0.005");
        assert_eq!(xml_double(2e-6), "2e-6");
        assert_eq!(xml_double(1e8), "100000000.0");
        assert_eq!(xml_double(f64::INFINITY), "INF");
        assert_eq!(xml_double(f64::NEG_INFINITY), "-INF");
        assert_eq!(xml_double(f64::NAN), "NaN");
        for x in [0.06357618167828312, 1e-300, 1.7976931348623157e308, -0.0] {
            assert_eq!(xml_double(x).parse::<f64>().ok(), Some(x));
        }
    }

    #[test]
    fn escaping() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>\n"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;&#10;"
        );
    }

    #[test]
    fn every_model_renders() {
        for &k in ModelKind::ALL {
            let xml = render(k);
            assert!(xml.contains(k.def().guid));
            assert!(!xml.contains("inf\""));
            let html = render_documentation(k).expect("renders");
            for v in k.variables() {
                assert!(
                    html.contains(&format!("<code>{}</code>", escape(v.name))),
                    "{}",
                    v.name
                );
            }
        }
    }
}
