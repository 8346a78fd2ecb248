//! Renders, from the variable table (the one source of truth, `crates/models/models.toml` via
//! its build script), the two generated files of each FMU:
//!
//! - [`render`]: `modelDescription.xml` (FMI 2.0 Co-Simulation), with the unit definitions
//!   ([`base_unit`] knows the SI exponents of every unit the table uses), the enumeration types,
//!   the log categories, the default experiment, the variables in table order and the model
//!   structure (outputs and initial unknowns by the FMI 2.0 rules);
//! - [`render_documentation`]: `documentation/index.html`, a self-contained page with the
//!   physics of the model (the book's equations with their numbers, the corrections of known
//!   misprints) and a table of every variable, generated from [`VARIABLES`].
//!
//! The per-model prose lives in this module ([`ModelDoc`], one per [`ModelKind`], chosen by an
//! exhaustive `match` so that a new model cannot be packaged without its documentation). It is
//! static, trusted HTML; everything that comes from the table is escaped.
//!
//! The packaging step (`packaging/`) calls these functions; `tests/model_description.rs` reads the
//! packaged XML back and checks it against the table independently of this code.
//!
//! [`VARIABLES`]: leadscrew_models::table::VARIABLES

use leadscrew_models::table::{
    Causality, EnumDef, Initial, Start, VarDef, VarType, Variability, ENUMERATIONS, LOG_CATEGORIES,
};
use leadscrew_models::ModelKind;
use std::collections::BTreeSet;
use std::fmt::Write as _;

mod schematic;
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

/// The attributes of `<DefaultExperiment>`, in the order written.
pub const DEFAULT_EXPERIMENT: &[(&str, &str)] = &[
    ("startTime", "0"),
    ("stopTime", "1"),
    ("tolerance", "1e-8"),
    ("stepSize", "1e-3"),
];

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

/// 1-based indices of the initial unknowns (`<ModelStructure><InitialUnknowns>`), ascending. For
/// Co-Simulation (FMI 2.0, 2.2.8): the outputs with initial `approx` or `calculated` and the
/// calculated parameters (there are no state derivatives in the model structure of a
/// Co-Simulation FMU).
pub fn initial_unknown_indices(kind: ModelKind) -> Vec<usize> {
    model_variables(kind)
        .iter()
        .enumerate()
        .filter(|(_, v)| match v.causality {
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

/// The enumeration types the model's variables use, in table order.
pub fn enumerations(kind: ModelKind) -> Vec<&'static EnumDef> {
    ENUMERATIONS
        .iter()
        .filter(|e| kind.variables().any(|v| v.declared_type == Some(e.name)))
        .collect()
}

fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn initial_name(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

fn type_name(t: VarType) -> &'static str {
    match t {
        VarType::Real => "Real",
        VarType::Integer => "Integer",
        VarType::Boolean => "Boolean",
        VarType::Enumeration => "Enumeration",
    }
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
    let _ = writeln!(x, "  version=\"{}\"", escape(env!("CARGO_PKG_VERSION")));
    let _ = writeln!(x, "  generationTool=\"{}\"", escape(GENERATION_TOOL));
    let _ = writeln!(x, "  variableNamingConvention=\"flat\"");
    let _ = writeln!(x, "  numberOfEventIndicators=\"0\">");

    let _ = write!(
        x,
        "\n  <CoSimulation\n    modelIdentifier=\"{}\"",
        escape(def.identifier)
    );
    for (name, value) in CO_SIMULATION_FLAGS {
        let _ = write!(x, "\n    {name}=\"{value}\"");
    }
    x.push_str("/>\n");

    let units = units(kind);
    if !units.is_empty() {
        x.push_str("\n  <UnitDefinitions>\n");
        for u in units {
            match base_unit(u) {
                Some(b) => {
                    let _ = write!(x, "    <Unit name=\"{}\">\n      <BaseUnit", escape(u));
                    for (name, e) in b.attributes() {
                        let _ = write!(x, " {name}=\"{e}\"");
                    }
                    x.push_str("/>\n    </Unit>\n");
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

    let enums = enumerations(kind);
    if !enums.is_empty() {
        x.push_str("\n  <TypeDefinitions>\n");
        for e in enums {
            let _ = writeln!(
                x,
                "    <SimpleType name=\"{}\" description=\"{}\">\n      <Enumeration>",
                escape(e.name),
                escape(e.description)
            );
            for it in e.items {
                let _ = writeln!(
                    x,
                    "        <Item name=\"{}\" value=\"{}\" description=\"{}\"/>",
                    escape(it.name),
                    it.value,
                    escape(it.description)
                );
            }
            x.push_str("      </Enumeration>\n    </SimpleType>\n");
        }
        x.push_str("  </TypeDefinitions>\n");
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
            causality_name(v.causality),
            variability_name(v.variability)
        );
        if let Some(init) = v.initial {
            let _ = write!(x, "\n      initial=\"{}\"", initial_name(init));
        }
        x.push_str(">\n      <");
        x.push_str(type_name(v.ty));
        if let Some(d) = v.declared_type {
            let _ = write!(x, " declaredType=\"{}\"", escape(d));
        }
        if let Some(u) = v.unit {
            let _ = write!(x, " unit=\"{}\"", escape(u));
        }
        if let Some(s) = v.start {
            let _ = write!(x, " start=\"{}\"", escape(&start_text(s)));
        }
        x.push_str("/>\n    </ScalarVariable>\n");
    }
    x.push_str("  </ModelVariables>\n");

    x.push_str("\n  <ModelStructure>\n");
    let outputs = output_indices(kind);
    if !outputs.is_empty() {
        x.push_str("    <Outputs>\n");
        for i in outputs {
            let _ = writeln!(x, "      <Unknown index=\"{i}\"/>");
        }
        x.push_str("    </Outputs>\n");
    }
    let initial = initial_unknown_indices(kind);
    if !initial.is_empty() {
        x.push_str("    <InitialUnknowns>\n");
        for i in initial {
            let _ = writeln!(x, "      <Unknown index=\"{i}\"/>");
        }
        x.push_str("    </InitialUnknowns>\n");
    }
    x.push_str("  </ModelStructure>\n\n</fmiModelDescription>\n");
    x
}

// ------------------------------------------------------------------------------ documentation

/// An event of the event table of MODELS.md that a model can have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Event {
    SlipStops,
    Breakaway,
    FlankRigid,
    FlankCompliant,
    Backlash,
    LiftOff,
    EffectiveInertia,
}

impl Event {
    /// (what happens, the function that crosses zero, what the FMU does), as HTML.
    fn row(self) -> (&'static str, &'static str, &'static str) {
        match self {
            Event::SlipStops => (
                "a slipping friction group stops",
                "its slip velocity u",
                "decides stick, slip forward or slip backward from u̇₊ and u̇₋ (below); \
                 both possible is reported as ambiguous",
            ),
            Event::Breakaway => (
                "a stuck friction group breaks away",
                "u̇₊ rising through 0 (forward) or u̇₋ falling through 0 (backward)",
                "starts slipping in that direction",
            ),
            Event::FlankRigid => (
                "the load moves to the other thread flank",
                "N (its sign is held by the mode between events)",
                "flips the flank, and with it the sign of μ<sub>s</sub>",
            ),
            Event::FlankCompliant => (
                "the load moves to the other thread flank",
                "N = N(δ, δ̇)",
                "flips the sign of μ<sub>s</sub> = μ sgn(v<sub>s</sub> N)",
            ),
            Event::Backlash => (
                "thread contact begins or ends",
                "|δ| − δ<sub>b</sub>/2",
                "switches between free flight (N = 0) and contact by (5.27); \
                 output <code>in_contact</code>",
            ),
            Event::LiftOff => (
                "the main nut half lifts off its flank",
                "N<sub>1</sub>",
                "the model has left its domain (the book: the number of degrees of freedom rises \
                 to two and thread impacts begin): reported, not simulated through",
            ),
            Event::EffectiveInertia => (
                "kinematic constraint instability (Painlevé, Ch. 8)",
                "A = w · M<sup>−1</sup> (v<sub>n</sub> − μ<sub>s</sub> v<sub>t</sub>)",
                "no consistent N (or two) exists: reported with the time, the sign and the \
                 effective inertia; the simulation does not continue with a made-up N",
            ),
        }
    }
}

/// The documentation of one model: static HTML fragments, written from MODELS.md and the book.
#[derive(Debug)]
pub struct ModelDoc {
    /// The model in words.
    pub overview: &'static str,
    /// Generalized coordinates q.
    pub q: &'static str,
    /// Mass matrix M.
    pub mass: &'static str,
    /// Smooth applied forces f(q, q̇, t).
    pub f: &'static str,
    /// Contact normal direction v_n.
    pub v_n: &'static str,
    /// Contact tangent direction v_t.
    pub v_t: &'static str,
    /// Contact law.
    pub contact: &'static str,
    /// Continuous states.
    pub states: &'static str,
    /// Which friction elements stick and slip together.
    pub groups: &'static str,
    /// The book's equations of the model, with their numbers.
    pub book: &'static str,
    /// The known misprints of the printed equations that the implementation corrects (empty: none).
    pub corrections: &'static str,
    events: &'static [Event],
}

const RIGID_EVENTS: &[Event] = &[
    Event::SlipStops,
    Event::Breakaway,
    Event::FlankRigid,
    Event::EffectiveInertia,
];
const COMPLIANT_EVENTS: &[Event] = &[Event::SlipStops, Event::Breakaway, Event::FlankCompliant];

const F_BASIC: &str = "( k(θ<sub>i</sub> − θ) − cθ̇ ,  R − c<sub>x</sub>ẋ )";
const VN_2: &str = "( r<sub>m</sub> sin λ ,  −cos λ )";
const VT_2: &str = "( r<sub>m</sub> cos λ ,  sin λ )";

/// The documentation of `kind`.
pub fn model_doc(kind: ModelKind) -> ModelDoc {
    match kind {
        ModelKind::Basic => ModelDoc {
            overview: r#"<p>The motor drives the lead screw through a flexible coupling of torsional
stiffness k whose motor-side end follows the prescribed angle θ<sub>i</sub> (parameter
<code>drive</code>: the input <code>theta_in</code> itself, or the integral of
<code>omega_in</code>). The screw, of moment of inertia I, turns in supports with viscous damping c
and Coulomb friction torque T<sub>0</sub>. The nut and the payload, of mass m, slide on a bearing
with viscous damping c<sub>x</sub> and Coulomb friction force F<sub>0</sub>, and carry the external
axial force R (input <code>F_load</code>, positive along +x; a resisting load is negative).</p>
<p>The threads form a rigid kinematic pair, x = r<sub>m</sub> tan λ · θ (2.3): the model has one
degree of freedom and two continuous states, θ and θ̇. The thread normal force N is the force of
that constraint; its sign tells which flank carries the load, and the thread friction force
μ<sub>s</sub>N (5.8) opposes the sliding on that flank. Because μ<sub>s</sub> depends on the sign
of N, N is found by trying both signs and keeping the consistent one (the book: "solved
iteratively", after (5.14)).</p>
<p>The parameter <code>configuration</code> selects one of the four arrangements of Sect. 5.3:
<i>standard</i> (5.3: the screw rotates, the nut and the payload translate), <i>inverted</i>
(5.3.1: the nut is driven and the screw translates), <i>fixed nut</i> (5.3.2: the screw and
everything on it translate) and <i>fixed screw</i> (5.3.3: the nut rotates and translates with
motor and payload). All four have the equation of motion (5.18); only what I and m stand for
changes, so equal I and m give identical trajectories.</p>"#,
            q: "( θ ,  x )",
            mass: "diag( I ,  m )",
            f: F_BASIC,
            v_n: VN_2,
            v_t: VT_2,
            contact: "rigid: w · q = 0 with w = ( r<sub>m</sub> tan λ ,  −1 ), N its Lagrange multiplier",
            states: "2: θ, θ̇ (x and ẋ follow from the constraint)",
            groups: r#"<p>Under the constraint every slip velocity is a multiple of θ̇
(v<sub>s</sub> = r<sub>m</sub> θ̇ / cos λ (5.2), ẋ = r<sub>m</sub> tan λ · θ̇): the threads, the
screw supports and the nut bearing stick and slip together, as one friction group with velocity
θ̇ (output <code>mode</code>).</p>"#,
            book: r#"<p>Torque and axial force on the screw and the nut:</p>
<div class="eq"><span>T = k(θ<sub>i</sub> − θ) − cθ̇ − T<sub>0</sub> sgn θ̇,
&nbsp;&nbsp; P = R − c<sub>x</sub>ẋ − F<sub>0</sub> sgn ẋ</span><span class="no">(5.15)</span></div>
<p>Newton's law for the screw and the nut:</p>
<div class="eq"><span>I θ̈ = T + r<sub>m</sub> (N sin λ − F<sub>f</sub> cos λ)</span><span class="no">(5.16)</span></div>
<div class="eq"><span>m ẍ = −N cos λ − F<sub>f</sub> sin λ + P</span><span class="no">(5.17)</span></div>
<p>Eliminating N with the constraint (2.3) and F<sub>f</sub> = μ<sub>s</sub>N gives the equation of
motion, with ξ of (5.11):</p>
<div class="eq"><span>(I − r<sub>m</sub>² tan λ ξ m) θ̈ + kθ + (c − r<sub>m</sub>² tan λ ξ c<sub>x</sub>) θ̇
= kθ<sub>i</sub> − r<sub>m</sub> ξ (R − F<sub>0</sub> sgn θ̇) − T<sub>0</sub> sgn θ̇</span><span class="no">(5.18)</span></div>
<p>and the normal force (s = sgn θ̇), in the form Newton's law gives (see the corrections below):</p>
<div class="eq"><span>N = [ (R − F<sub>0</sub>s) I − I c<sub>x</sub> r<sub>m</sub> tan λ θ̇
+ m r<sub>m</sub> tan λ (k(θ − θ<sub>i</sub>) + cθ̇ + T<sub>0</sub>s) ]
/ [ (cos λ + μ<sub>s</sub> sin λ)(I − r<sub>m</sub>² tan λ ξ m) ]</span><span class="no">(5.19), corrected</span></div>
<p>The kinematic constraint instability: A = (cos λ + μ<sub>s</sub> sin λ)(I − r<sub>m</sub>² tan λ ξ m)/(I m).
When the effective inertia I − r<sub>m</sub>² tan λ ξ m is ≤ 0 for the sign in play, no consistent N
exists (or two do).</p>"#,
            corrections: r#"<p><b>(5.19)</b>: the damping term of the numerator is printed as
m r<sub>m</sub> tan λ (c − r<sub>m</sub>² tan λ ξ c<sub>x</sub>) θ̇; Newton's law (5.16), (5.17) with
(2.3) gives m r<sub>m</sub> tan λ c θ̇ − I c<sub>x</sub> r<sub>m</sub> tan λ θ̇, as in N above. The two
differ whenever c<sub>x</sub> ≠ 0. The FMU computes N from Newton's law on each body (the generic
form), so its N is the corrected one.</p>"#,
            events: RIGID_EVENTS,
        },
        ModelKind::Antibacklash => ModelDoc {
            overview: r#"<p>The drive of the basic model (Sect. 5.3, standard configuration) with an
antibacklash nut: the nut is made of two halves joined by a spring of stiffness k<sub>n</sub>,
compressed by δ<sub>n</sub>, so that the preload P = k<sub>n</sub>δ<sub>n</sub> acts between them.
(In this section of the book P is the preload, not the axial force of (5.15).) The main half
carries the load on its flank with the normal force N<sub>1</sub> &gt; 0; the second half is
massless and presses the opposite flank with</p>
<div class="eq"><span>N<sub>2</sub> = P / (cos λ − μ s sin λ),&nbsp;&nbsp; s = sgn θ̇</span><span class="no">(from (5.22))</span></div>
<p>Its contribution to the generalized forces is (−r<sub>m</sub> ξ<sub>2</sub> P, +P). The threads of
the main half are a rigid kinematic pair (2.3): one degree of freedom, two continuous states,
θ and θ̇. The preload adds the resisting torque −r<sub>m</sub>(ξ<sub>1</sub> + ξ<sub>2</sub>)P: the
increased friction of a preloaded nut.</p>
<p>The formulation holds while N<sub>1</sub> &gt; 0. When the load pulls the main half off its
flank (N<sub>1</sub> → 0, e.g. by a large assisting load) the model has left its domain: the book
says the number of degrees of freedom rises to two and thread impacts begin. The FMU detects and
reports this; it does not simulate through it.</p>"#,
            q: "( θ ,  x )",
            mass: "diag( I ,  m )",
            f: "( k(θ<sub>i</sub> − θ) − cθ̇ − r<sub>m</sub> ξ<sub>2</sub> P ,  R − c<sub>x</sub>ẋ + P ) \
                (the preloaded half included)",
            v_n: VN_2,
            v_t: VT_2,
            contact: "rigid, main half: w · q = 0 with w = ( r<sub>m</sub> tan λ ,  −1 ), \
                      N = N<sub>1</sub> &gt; 0 its Lagrange multiplier",
            states: "2: θ, θ̇ (x and ẋ follow from the constraint)",
            groups: r#"<p>As in the basic model, all slip velocities are multiples of θ̇: the threads
of both halves, the screw supports and the nut bearing form one friction group (output
<code>mode</code>).</p>"#,
            book: r#"<p>Newton's law for the screw and the nut (μ sgn θ̇ = μ<sub>s</sub> on the main
half):</p>
<div class="eq"><span>I θ̈ = k(θ<sub>i</sub> − θ) − cθ̇ + r<sub>m</sub>(N<sub>1</sub> sin λ − μ sgn(θ̇) N<sub>1</sub> cos λ)
+ r<sub>m</sub>(−N<sub>2</sub> sin λ − μ sgn(θ̇) N<sub>2</sub> cos λ) − T<sub>0</sub> sgn θ̇</span><span class="no">(5.20)</span></div>
<div class="eq"><span>m ẍ = −c<sub>x</sub>ẋ − N<sub>1</sub> cos λ − μ sgn(θ̇) N<sub>1</sub> sin λ + R − F<sub>0</sub> sgn ẋ + P</span><span class="no">(5.21)</span></div>
<div class="eq"><span>P = N<sub>2</sub> cos λ − μ sgn(θ̇) N<sub>2</sub> sin λ</span><span class="no">(5.22)</span></div>
<p>Combined with (2.3), with s = sgn θ̇:</p>
<div class="eq"><span>(I − r<sub>m</sub>² tan λ ξ<sub>1</sub> m) θ̈ + kθ + (c − r<sub>m</sub>² tan λ ξ<sub>1</sub> c<sub>x</sub>) θ̇
= kθ<sub>i</sub> − r<sub>m</sub> ξ<sub>1</sub> (R − F<sub>0</sub>s) − T<sub>0</sub>s − r<sub>m</sub>(ξ<sub>1</sub> + ξ<sub>2</sub>) P</span><span class="no">(Sect. 5.4)</span></div>
<div class="eq"><span>ξ<sub>1</sub> = (μs − tan λ)/(1 + μs tan λ),&nbsp;&nbsp;
ξ<sub>2</sub> = (μs + tan λ)/(1 − μs tan λ)</span><span class="no">(Sect. 5.4)</span></div>
<p>and the normal force on the main half, in the form Newton's law gives (see the corrections
below):</p>
<div class="eq"><span>N<sub>1</sub> = [ (R − F<sub>0</sub>s) I − I c<sub>x</sub> r<sub>m</sub> tan λ θ̇
+ m r<sub>m</sub> tan λ (k(θ − θ<sub>i</sub>) + cθ̇ + T<sub>0</sub>s) + (I + r<sub>m</sub>² tan λ ξ<sub>2</sub> m) P ]
/ [ (cos λ + μs sin λ)(I − r<sub>m</sub>² tan λ ξ<sub>1</sub> m) ]</span><span class="no">(Sect. 5.4), corrected</span></div>"#,
            corrections: r#"<p>The printed expression for N<sub>1</sub> (unnumbered, after the
reduced equation of Sect. 5.4) has two terms that differ from Newton's law (5.20)–(5.22) with (2.3);
the FMU computes N<sub>1</sub> from Newton's law on each body, so it is the corrected one above:</p>
<ul>
<li>the damping term is printed as m r<sub>m</sub> tan λ (c − r<sub>m</sub>² tan λ ξ<sub>1</sub> c<sub>x</sub>) θ̇,
as in (5.19); Newton's law gives m r<sub>m</sub> tan λ c θ̇ − I c<sub>x</sub> r<sub>m</sub> tan λ θ̇
(they differ whenever c<sub>x</sub> ≠ 0);</li>
<li>the coefficient of the preload is printed as (I + tan λ ξ<sub>1</sub> m r<sub>m</sub>²); Newton's
law gives (I + tan λ ξ<sub>2</sub> m r<sub>m</sub>²). Check: for a massless screw (I → 0) without
friction, the torque balance of the screw gives N<sub>1</sub> sin λ = −T/r<sub>m</sub> + P tan λ,
which the corrected form reproduces and the printed one does not.</li>
</ul>"#,
            events: &[
                Event::SlipStops,
                Event::Breakaway,
                Event::LiftOff,
                Event::EffectiveInertia,
            ],
        },
        ModelKind::ThreadCompliance => ModelDoc {
            overview: r#"<p>The drive of the basic model with compliant threads (Sect. 5.5): the
kinematic pair of the threads is replaced by a spring and a damper acting on the thread deflection
(interference)</p>
<div class="eq"><span>δ = x cos λ − r<sub>m</sub> θ sin λ</span><span class="no">(5.23)</span></div>
<p>with the linear contact law N = k<sub>c</sub>δ + c<sub>c</sub>δ̇ (5.24). The nut position x
becomes a degree of freedom of its own: two degrees of freedom, four continuous states
(θ, θ̇, x, ẋ). N is a function of the state, so no iteration on its sign is needed and the
kinematic constraint instability cannot occur; when N changes sign, the load moves to the other
flank, and the direction of the thread friction with it.</p>"#,
            q: "( θ ,  x )",
            mass: "diag( I ,  m )",
            f: F_BASIC,
            v_n: VN_2,
            v_t: VT_2,
            contact: "compliant, linear (5.24): N = k<sub>c</sub>δ + c<sub>c</sub>δ̇ with δ = −v<sub>n</sub> · q",
            states: "4: θ, θ̇, x, ẋ",
            groups: r#"<p>The thread sliding velocity is v<sub>s</sub> = v<sub>t</sub> · q̇ =
r<sub>m</sub> cos λ θ̇ + sin λ ẋ, the full expression of Remark 5.1
(r<sub>m</sub>θ̇/cos λ + δ̇ tan λ); the FMU does not use the remark's small-angle approximation
v<sub>s</sub> ≈ r<sub>m</sub>θ̇/cos λ. The threads (v<sub>s</sub>), the screw supports (θ̇) and the
nut bearing (ẋ) are three friction groups that stick and slip independently (outputs
<code>mode</code>, <code>mode_support</code>, <code>mode_nut</code>).</p>"#,
            book: r#"<p>Substituting (5.24) and (5.23) into (5.16) and (5.17):</p>
<div class="eq"><span>I θ̈ = k(θ<sub>i</sub> − θ) − cθ̇ + r<sub>m</sub>k<sub>c</sub>(x cos λ − r<sub>m</sub>θ sin λ)(sin λ − μ<sub>s</sub> cos λ)
+ r<sub>m</sub>c<sub>c</sub>(ẋ cos λ − r<sub>m</sub>θ̇ sin λ)(sin λ − μ<sub>s</sub> cos λ) − T<sub>0</sub> sgn θ̇</span><span class="no">(5.25)</span></div>
<div class="eq"><span>m ẍ = −c<sub>x</sub>ẋ − k<sub>c</sub>(x cos λ − r<sub>m</sub>θ sin λ)(cos λ + μ<sub>s</sub> sin λ)
− c<sub>c</sub>(ẋ cos λ − r<sub>m</sub>θ̇ sin λ)(cos λ + μ<sub>s</sub> sin λ) + R − F<sub>0</sub> sgn ẋ</span><span class="no">(5.26)</span></div>
<p>with μ<sub>s</sub> of (5.9). They are the generic form for this model.</p>"#,
            corrections: "",
            events: COMPLIANT_EVENTS,
        },
        ModelKind::Backlash => ModelDoc {
            overview: r#"<p>The compliant-thread model of Sect. 5.5 with backlash (Sect. 5.5.1): the
flanks are δ<sub>b</sub> apart (parameter <code>backlash</code>, measured normal to the flank), and
the contact force follows (5.27) instead of (5.24). With g = |δ| − δ<sub>b</sub>/2, N = 0 while
g ≤ 0 (free flight between the flanks, output <code>in_contact</code> false); otherwise</p>
<div class="eq"><span>N = k<sub>c</sub>(δ ∓ δ<sub>b</sub>/2) g<sup>n</sup> + c<sub>c</sub> δ̇ g<sup>n</sup>,&nbsp;&nbsp;
− for δ &gt; δ<sub>b</sub>/2, + for δ &lt; −δ<sub>b</sub>/2</span><span class="no">(5.27)</span></div>
<p>n is the contact exponent (parameter <code>contact_exponent</code>, n ≥ 0; the bound the book
puts on it is not legible in the source text). With n &gt; 0 the damping term vanishes at the
start of contact, so the force is continuous between free flight and contact. k<sub>c</sub> and
c<sub>c</sub> then have the units N/m<sup>1+n</sup> and N s/m<sup>1+n</sup> (N/m and N s/m for
n = 0), which is why these two variables carry no unit attribute. With δ<sub>b</sub> = 0 and
n = 0 the law is exactly (5.24).</p>
<p>As printed, the damping term can pull (N of the sign opposite to the flank in contact) while
the flanks separate quickly. That is the book's law and the default; the parameter
<code>clamp_pull</code> = true clamps such pull to zero.</p>
<p>Two degrees of freedom, four continuous states (θ, θ̇, x, ẋ).</p>"#,
            q: "( θ ,  x )",
            mass: "diag( I ,  m )",
            f: F_BASIC,
            v_n: VN_2,
            v_t: VT_2,
            contact: "compliant with backlash (5.27), δ = −v<sub>n</sub> · q = x cos λ − r<sub>m</sub> θ sin λ (5.23)",
            states: "4: θ, θ̇, x, ẋ",
            groups: r#"<p>As in Sect. 5.5: the thread sliding velocity is v<sub>s</sub> =
v<sub>t</sub> · q̇ exactly (Remark 5.1 without its approximation), and the threads, the screw
supports (θ̇) and the nut bearing (ẋ) are three independent friction groups (outputs
<code>mode</code>, <code>mode_support</code>, <code>mode_nut</code>). In free flight N = 0, so the
threads carry no friction.</p>"#,
            book: r#"<p>The contact force (5.27), written out:</p>
<div class="eq"><span>N = k<sub>c</sub>(δ + δ<sub>b</sub>/2)|δ + δ<sub>b</sub>/2|<sup>n</sup> + c<sub>c</sub>δ̇|δ + δ<sub>b</sub>/2|<sup>n</sup>,&nbsp;&nbsp; δ &lt; −δ<sub>b</sub>/2</span><span class="no">(5.27)</span></div>
<div class="eq"><span>N = 0,&nbsp;&nbsp; −δ<sub>b</sub>/2 ≤ δ ≤ δ<sub>b</sub>/2</span><span class="no"></span></div>
<div class="eq"><span>N = k<sub>c</sub>(δ − δ<sub>b</sub>/2)|δ − δ<sub>b</sub>/2|<sup>n</sup> + c<sub>c</sub>δ̇|δ − δ<sub>b</sub>/2|<sup>n</sup>,&nbsp;&nbsp; δ &gt; δ<sub>b</sub>/2</span><span class="no"></span></div>
<p>The equations of motion are (5.16) and (5.17) with this N, as (5.25), (5.26) are for (5.24).</p>"#,
            corrections: "",
            events: &[Event::SlipStops, Event::Breakaway, Event::FlankCompliant, Event::Backlash],
        },
        ModelKind::SupportCompliance => ModelDoc {
            overview: r#"<p>The basic model with axially compliant screw supports (Sect. 5.6): a
spring k<sub>1</sub> and a damper c<sub>1</sub> let the lead screw, of axial mass m<sub>1</sub>,
move axially (position x<sub>1</sub>). The threads remain a rigid kinematic pair,</p>
<div class="eq"><span>x − x<sub>1</sub> = r<sub>m</sub> tan λ · θ</span><span class="no">(5.29)</span></div>
<p>so that of the coordinates (θ, x, x<sub>1</sub>) two are free: four continuous states
(θ, θ̇, x<sub>1</sub>, ẋ<sub>1</sub>); x and ẋ follow from the constraint. The book neglects the
damping c<sub>x</sub> of the nut bearing here "for simplicity"; the FMU keeps it
(c<sub>x</sub> = 0 recovers the book). The kinematic constraint instability (Painlevé) shows in A
of (5.38).</p>"#,
            q: "( θ ,  x ,  x<sub>1</sub> )",
            mass: "diag( I ,  m ,  m<sub>1</sub> )",
            f: "( k(θ<sub>i</sub> − θ) − cθ̇ ,  R − c<sub>x</sub>ẋ ,  −k<sub>1</sub>x<sub>1</sub> − c<sub>1</sub>ẋ<sub>1</sub> )",
            v_n: "( r<sub>m</sub> sin λ ,  −cos λ ,  cos λ )",
            v_t: "( r<sub>m</sub> cos λ ,  sin λ ,  −sin λ )",
            contact: "rigid: w · q = 0 with w = ( r<sub>m</sub> tan λ ,  −1 ,  1 ) (5.37), N its Lagrange multiplier",
            states: "4: θ, θ̇, x<sub>1</sub>, ẋ<sub>1</sub> (x and ẋ follow from the constraint)",
            groups: r#"<p>Under the constraint the thread sliding velocity is v<sub>s</sub> =
r<sub>m</sub>θ̇/cos λ, a multiple of θ̇: the threads and the screw supports stick and slip together
as one group. The nut bearing (ẋ = r<sub>m</sub> tan λ θ̇ + ẋ<sub>1</sub>) is a group of its own.</p>"#,
            book: r#"<p>The axial motion of the screw:</p>
<div class="eq"><span>m<sub>1</sub>ẍ<sub>1</sub> = −k<sub>1</sub>x<sub>1</sub> − c<sub>1</sub>ẋ<sub>1</sub> + N cos λ + F<sub>f</sub> sin λ</span><span class="no">(5.28)</span></div>
<p>with (5.16), (5.17) and the constraint (5.29). Eliminating N (book: c<sub>x</sub> = 0):</p>
<div class="eq"><span>(I − tan λ ξ m r<sub>m</sub>²) θ̈ − r<sub>m</sub> ξ m ẍ<sub>1</sub>
= k(θ<sub>i</sub> − θ) − cθ̇ − r<sub>m</sub> ξ (R − F<sub>0</sub> sgn ẋ) − T<sub>0</sub> sgn θ̇</span><span class="no">(5.30)</span></div>
<div class="eq"><span>(m<sub>1</sub> + m) ẍ<sub>1</sub> + m r<sub>m</sub> tan λ θ̈
= −k<sub>1</sub>x<sub>1</sub> − c<sub>1</sub>ẋ<sub>1</sub> + R − F<sub>0</sub> sgn ẋ</span><span class="no">(5.31)</span></div>
<p>The normal force is (5.32). In the alternative formulation of Sect. 5.6.1 (the generic form
above), M is (5.33), the applied forces −H (5.34), v<sub>n</sub> (5.35), v<sub>t</sub> (5.36) and w
(5.37); the constraint force is N = −(w · M<sup>−1</sup>F)/A with</p>
<div class="eq"><span>A = (cos λ + μ<sub>s</sub> sin λ) I<sup>−1</sup> (−r<sub>m</sub>² tan λ ξ + I/m + I/m<sub>1</sub>)</span><span class="no">(5.38)</span></div>
<p>and the reduced equations of motion (5.40), (5.41) are equivalent to (5.30), (5.31).</p>"#,
            corrections: r#"<p>None known: (5.30), (5.31) and (5.38) agree with Newton's law as
printed (with c<sub>x</sub> = 0, which the book assumes).</p>"#,
            events: RIGID_EVENTS,
        },
        ModelKind::ThreadSupportCompliance => ModelDoc {
            overview: r#"<p>The combination of Sects. 5.5 and 5.6 (Sect. 5.7): compliant threads and
axially compliant screw supports. The equations of motion are (5.16), (5.17) and (5.28); the
contact force is the linear law (5.24) with the thread deflection</p>
<div class="eq"><span>δ = (x − x<sub>1</sub>) cos λ − r<sub>m</sub> θ sin λ</span><span class="no">(Sect. 5.7)</span></div>
<p>Three degrees of freedom, six continuous states (θ, θ̇, x, ẋ, x<sub>1</sub>, ẋ<sub>1</sub>). As
in Sect. 5.6 the FMU keeps the damping c<sub>x</sub> of the nut bearing, which the book neglects
(c<sub>x</sub> = 0 recovers the book). N is a function of the state: no kinematic constraint
instability; a sign change of N moves the load to the other flank.</p>"#,
            q: "( θ ,  x ,  x<sub>1</sub> )",
            mass: "diag( I ,  m ,  m<sub>1</sub> )",
            f: "( k(θ<sub>i</sub> − θ) − cθ̇ ,  R − c<sub>x</sub>ẋ ,  −k<sub>1</sub>x<sub>1</sub> − c<sub>1</sub>ẋ<sub>1</sub> )",
            v_n: "( r<sub>m</sub> sin λ ,  −cos λ ,  cos λ )",
            v_t: "( r<sub>m</sub> cos λ ,  sin λ ,  −sin λ )",
            contact: "compliant, linear (5.24): N = k<sub>c</sub>δ + c<sub>c</sub>δ̇ with δ = −v<sub>n</sub> · q",
            states: "6: θ, θ̇, x, ẋ, x<sub>1</sub>, ẋ<sub>1</sub>",
            groups: r#"<p>The thread sliding velocity is v<sub>s</sub> = v<sub>t</sub> · q̇ exactly
(Remark 5.1 without its approximation). The threads, the screw supports (θ̇) and the nut bearing
(ẋ) are three independent friction groups (outputs <code>mode</code>, <code>mode_support</code>,
<code>mode_nut</code>).</p>"#,
            book: r#"<p>Newton's law for the screw rotation (5.16), the nut (5.17) and the axial
motion of the screw (5.28):</p>
<div class="eq"><span>I θ̈ = k(θ<sub>i</sub> − θ) − cθ̇ − T<sub>0</sub> sgn θ̇ + r<sub>m</sub>(N sin λ − F<sub>f</sub> cos λ)</span><span class="no">(5.16)</span></div>
<div class="eq"><span>m ẍ = −N cos λ − F<sub>f</sub> sin λ + R − c<sub>x</sub>ẋ − F<sub>0</sub> sgn ẋ</span><span class="no">(5.17)</span></div>
<div class="eq"><span>m<sub>1</sub>ẍ<sub>1</sub> = −k<sub>1</sub>x<sub>1</sub> − c<sub>1</sub>ẋ<sub>1</sub> + N cos λ + F<sub>f</sub> sin λ</span><span class="no">(5.28)</span></div>
<p>with N = k<sub>c</sub>δ + c<sub>c</sub>δ̇ (5.24) and F<sub>f</sub> = μ<sub>s</sub>N (5.8).</p>"#,
            corrections: "",
            events: COMPLIANT_EVENTS,
        },
        ModelKind::NutCompliance => ModelDoc {
            overview: r#"<p>The basic model with a rotationally compliant nut (Sect. 5.8): the nut,
of moment of inertia I<sub>2</sub>, can rotate (angle θ<sub>2</sub>) against a mounting of
rotational stiffness k<sub>2</sub> and damping c<sub>2</sub>. The threads remain a rigid kinematic
pair,</p>
<div class="eq"><span>x = r<sub>m</sub> tan λ (θ − θ<sub>2</sub>)</span><span class="no">(5.42)</span></div>
<p>so that of the coordinates (θ, x, θ<sub>2</sub>) two are free: four continuous states
(θ, θ̇, θ<sub>2</sub>, θ̇<sub>2</sub>); x and ẋ follow from the constraint. The book neglects the
damping c<sub>x</sub> of the nut bearing here; the FMU keeps it (c<sub>x</sub> = 0 recovers the
book). The kinematic constraint instability (Painlevé) shows in A of (5.51).</p>"#,
            q: "( θ ,  x ,  θ<sub>2</sub> )",
            mass: "diag( I ,  m ,  I<sub>2</sub> )",
            f: "( k(θ<sub>i</sub> − θ) − cθ̇ ,  R − c<sub>x</sub>ẋ ,  −k<sub>2</sub>θ<sub>2</sub> − c<sub>2</sub>θ̇<sub>2</sub> )",
            v_n: "( r<sub>m</sub> sin λ ,  −cos λ ,  −r<sub>m</sub> sin λ )",
            v_t: "( r<sub>m</sub> cos λ ,  sin λ ,  −r<sub>m</sub> cos λ )",
            contact: "rigid: w · q = 0 with w = ( r<sub>m</sub> tan λ ,  −1 ,  −r<sub>m</sub> tan λ ) (5.50), N its Lagrange multiplier",
            states: "4: θ, θ̇, θ<sub>2</sub>, θ̇<sub>2</sub> (x and ẋ follow from the constraint)",
            groups: r#"<p>Under the constraint the thread sliding velocity is v<sub>s</sub> =
r<sub>m</sub>(θ̇ − θ̇<sub>2</sub>)/cos λ and the nut speed ẋ = r<sub>m</sub> tan λ (θ̇ − θ̇<sub>2</sub>):
the threads and the nut bearing stick and slip together as one group. The screw supports (θ̇) are a
group of their own.</p>"#,
            book: r#"<p>The rotation of the nut:</p>
<div class="eq"><span>I<sub>2</sub> θ̈<sub>2</sub> = −r<sub>m</sub>(N sin λ − F<sub>f</sub> cos λ) − k<sub>2</sub>θ<sub>2</sub> − c<sub>2</sub>θ̇<sub>2</sub></span><span class="no">(5.43)</span></div>
<p>with (5.16), (5.17) and the constraint (5.42). Eliminating N (book: c<sub>x</sub> = 0), in the
form Newton's law gives (see the corrections below), with ẋ = r<sub>m</sub> tan λ (θ̇ − θ̇<sub>2</sub>):</p>
<div class="eq"><span>(I − ξ m r<sub>m</sub>² tan λ) θ̈ + ξ m r<sub>m</sub>² tan λ θ̈<sub>2</sub>
= k(θ<sub>i</sub> − θ) − cθ̇ − r<sub>m</sub> ξ (R − F<sub>0</sub> sgn ẋ) − T<sub>0</sub> sgn θ̇</span><span class="no">(5.44), corrected</span></div>
<div class="eq"><span>(I<sub>2</sub> − ξ m r<sub>m</sub>² tan λ) θ̈<sub>2</sub> + ξ m r<sub>m</sub>² tan λ θ̈
= −k<sub>2</sub>θ<sub>2</sub> − c<sub>2</sub>θ̇<sub>2</sub> + r<sub>m</sub> ξ (R − F<sub>0</sub> sgn ẋ)</span><span class="no">(5.45), corrected</span></div>
<p>In the alternative formulation of Sect. 5.8.1 (the generic form above), M is (5.46), the applied
forces −H (5.47), v<sub>n</sub> (5.48), v<sub>t</sub> (5.49) and w (5.50); the constraint force is
N = −(w · M<sup>−1</sup>F)/A with</p>
<div class="eq"><span>A = (cos λ + μ<sub>s</sub> sin λ)(1/m − r<sub>m</sub>² tan λ ξ (1/I + 1/I<sub>2</sub>))</span><span class="no">(5.51), corrected</span></div>
<p>and the reduced equations of motion (5.53) are equivalent to (5.44), (5.45).</p>"#,
            corrections: r#"<ul>
<li><b>(5.44), (5.45)</b>: as printed they are dimensionally inconsistent (r<sub>m</sub> where
r<sub>m</sub>² belongs in the inertia coupling terms, and the load term without its factor
r<sub>m</sub>: ξ(R − F<sub>0</sub> sgn(θ̇ − θ̇<sub>2</sub>)) is a force in an equation of torques).
The corrected forms are given above.</li>
<li><b>(5.51)</b>: the printed A has r<sub>m</sub> tan λ ξ (1/I + 1/I<sub>2</sub>);
w · M<sup>−1</sup>(v<sub>n</sub> − μ<sub>s</sub>v<sub>t</sub>) gives r<sub>m</sub>² tan λ ξ
(1/I + 1/I<sub>2</sub>), as dimensions require.</li>
</ul>
<p>The FMU integrates the generic form (Newton's law on each body plus the constraint), so it
follows the corrected equations.</p>"#,
            events: RIGID_EVENTS,
        },
    }
}

const CSS: &str = r#"
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; max-width: 74em; margin: 2em auto;
       padding: 0 1em; line-height: 1.45; color: #1d1d1f; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.25em; border-bottom: 1px solid #ccc; padding-bottom: 0.15em; margin-top: 1.8em; }
h3 { font-size: 1.05em; }
.sub { color: #555; margin-top: 0; }
code { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 0.92em;
       background: #f3f3f5; padding: 0 0.2em; border-radius: 3px; }
.eq { display: flex; justify-content: space-between; align-items: baseline; gap: 2em;
      margin: 0.5em 0 0.5em 1.5em; }
.eq .no { color: #555; white-space: nowrap; font-family: "DejaVu Sans", Helvetica, sans-serif;
          font-size: 0.9em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.92em; }
th, td { border: 1px solid #d0d0d4; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f3; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
table.model td:first-child { white-space: nowrap; font-weight: bold; }
table.vars { width: 100%; }
table.vars td:nth-child(2), table.vars td:nth-child(8), table.vars td:nth-child(9) { white-space: nowrap; }
.note { background: #fff8e6; border-left: 4px solid #e0b040; padding: 0.4em 0.8em; }
footer { margin-top: 3em; color: #666; font-size: 0.85em; }
"#;

fn eq(out: &mut String, body: &str, number: &str) {
    let _ = writeln!(
        out,
        "<div class=\"eq\"><span>{body}</span><span class=\"no\">{number}</span></div>"
    );
}

fn start_cell(v: &VarDef) -> String {
    match v.start {
        None => "—".to_string(),
        Some(Start::Integer(i)) if v.ty == VarType::Enumeration => {
            let item = v
                .declared_type
                .and_then(|d| ENUMERATIONS.iter().find(|e| e.name == d))
                .and_then(|e| e.items.iter().find(|it| i64::from(it.value) == i));
            match item {
                Some(it) => format!("{i} ({})", escape(it.name)),
                None => i.to_string(),
            }
        }
        Some(s) => escape(&start_text(s)),
    }
}

/// `documentation/index.html` of the model: a self-contained page (inline CSS, no scripts, no
/// external resources) with the physics, the book's equation numbers, the corrected misprints,
/// and the interface generated from the variable table.
pub fn render_documentation(kind: ModelKind) -> String {
    let def = kind.def();
    let doc = model_doc(kind);
    let vars = model_variables(kind);
    let mut h = String::new();
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    let _ = writeln!(
        h,
        "<title>{} — {}</title>",
        escape(def.identifier),
        escape(def.title)
    );
    let _ = writeln!(h, "<style>{CSS}</style>\n</head>\n<body>");
    let _ = writeln!(h, "<h1>{}</h1>", escape(def.title));
    let _ = writeln!(
        h,
        "<p class=\"sub\">FMI 2.0 Co-Simulation FMU <code>{}</code> · book section {} · \
         O. Vahid-Araghi and F. Golnaraghi, <i>Friction-Induced Vibration in Lead Screw Drives</i> \
         (Springer, 2011), Ch. 5, “Mathematical Modeling of Lead Screw Drives”</p>",
        escape(def.identifier),
        escape(def.section)
    );

    h.push_str("<h2>The model</h2>\n");
    h.push_str("<figure>\n");
    h.push_str(&schematic(kind));
    h.push_str(
        "\n<figcaption>Schematic (not to scale): the motor turns the coupling end θ<sub>i</sub>; \
         springs are zig-zags, dampers pistons, hatching is the frame.</figcaption>\n</figure>\n",
    );
    h.push_str(doc.overview);
    h.push('\n');

    h.push_str("<h2>Equations of motion</h2>\n");
    h.push_str(
        "<p>Every model of the chapter is implemented in one generic form: generalized coordinates \
         q, a diagonal mass matrix M, smooth applied forces f(q, q̇, t), the thread contact \
         directions v<sub>n</sub> (normal) and v<sub>t</sub> (tangent), and friction elements j \
         with slip velocity u<sub>j</sub> = g<sub>j</sub> · q̇ (the book's vectors, Sects. 5.6.1 \
         and 5.8.1):</p>\n",
    );
    eq(
        &mut h,
        "M q̈ = f(q, q̇, t) + v<sub>n</sub> N − Σ<sub>j</sub> g<sub>j</sub> F<sub>j</sub>",
        "",
    );
    h.push_str(
        "<p>The book's per-model equations below are reduced forms of it. Where a printed reduced \
         form and the generic form disagree, the generic form (Newton's law on each body plus the \
         kinematic constraint) is right; the FMU integrates the generic form. For this model:</p>\n",
    );
    h.push_str("<table class=\"model\">\n");
    for (name, value) in [
        ("q", doc.q),
        ("M", doc.mass),
        ("f", doc.f),
        ("v<sub>n</sub>", doc.v_n),
        ("v<sub>t</sub>", doc.v_t),
        ("contact", doc.contact),
        ("continuous states", doc.states),
    ] {
        let _ = writeln!(h, "<tr><td>{name}</td><td>{value}</td></tr>");
    }
    h.push_str("</table>\n");
    h.push_str(
        "<p>e<sub>θ</sub>, e<sub>x</sub>, … are the unit vectors of q. The friction elements are \
         the threads (g = v<sub>t</sub>, u = v<sub>s</sub>, F<sup>max</sup> = μ(v<sub>s</sub>)|N|), \
         the screw supports (g = e<sub>θ</sub>, F<sup>max</sup> = T<sub>0</sub>) and the bearing \
         that carries the nut (g = e<sub>x</sub>, F<sup>max</sup> = F<sub>0</sub>); viscous damping \
         c, c<sub>x</sub> is part of f.</p>\n",
    );
    h.push_str("<h3>The book's equations</h3>\n");
    h.push_str(doc.book);
    h.push('\n');

    h.push_str("<h2>Friction</h2>\n");
    h.push_str(
        "<p>The coefficient of friction of the threads depends on their sliding velocity \
         v<sub>s</sub> (Tustin model):</p>\n",
    );
    eq(
        &mut h,
        "μ(v<sub>s</sub>) = μ̃<sub>1</sub> + μ̃<sub>2</sub> (exp(−|v<sub>s</sub>|/v<sub>0</sub>) − 1) \
         + μ̃<sub>3</sub> |v<sub>s</sub>|",
        "(5.1)",
    );
    h.push_str(
        "<p>μ̃<sub>1</sub> (<code>mu_coulomb</code>) is the value at rest (breakaway), \
         μ̃<sub>1</sub> − μ̃<sub>2</sub> (<code>mu_stribeck</code> = μ̃<sub>2</sub>) the Coulomb \
         level at speed, μ̃<sub>3</sub> (<code>mu_viscous</code>, s/m) the viscous slope and \
         v<sub>0</sub> (<code>v_stribeck</code>) the Stribeck velocity. For the rigid pair</p>\n",
    );
    eq(&mut h, "v<sub>s</sub> = r<sub>m</sub> θ̇ / cos λ", "(5.2)");
    h.push_str("<p>and (5.1) becomes the same law in θ̇:</p>\n");
    eq(
        &mut h,
        "μ = μ<sub>1</sub> + μ<sub>2</sub> exp(−r<sub>0</sub>|θ̇|) + μ<sub>3</sub>|θ̇|,&nbsp;&nbsp; \
         r<sub>0</sub> = r<sub>m</sub>/(v<sub>0</sub> cos λ), μ<sub>1</sub> = μ̃<sub>1</sub> − \
         μ̃<sub>2</sub>, μ<sub>2</sub> = μ̃<sub>2</sub>, μ<sub>3</sub> = μ̃<sub>3</sub> r<sub>m</sub>/cos λ",
        "(5.3)",
    );
    h.push_str("<p>The friction force of the threads is</p>\n");
    eq(
        &mut h,
        "F<sub>f</sub> = μ<sub>s</sub> N,&nbsp;&nbsp; μ<sub>s</sub> = μ sgn(v<sub>s</sub> N)",
        "(5.8), (5.9)",
    );
    h.push_str(
        "<p>its magnitude is μ|N|, and it opposes sliding on whichever flank carries the load. The \
         lead angle enters through</p>\n",
    );
    eq(
        &mut h,
        "ξ = (μ<sub>s</sub> − tan λ) / (1 + μ<sub>s</sub> tan λ)",
        "(5.11)",
    );
    h.push_str(
        "<p>The support friction T<sub>0</sub> and the nut-bearing friction F<sub>0</sub> are \
         Coulomb elements on θ̇ and on ẋ. Slipping, an element carries F<sub>j</sub> = \
         F<sub>j</sub><sup>max</sup> sgn(u<sub>j</sub>); stuck (u<sub>j</sub> held at 0), \
         |F<sub>j</sub>| ≤ F<sub>j</sub><sup>max</sup> evaluated at zero velocity. Friction is \
         exact: a stuck / forward / backward state machine per friction group (as in Modelica's \
         PartialFriction), without regularisation.</p>\n",
    );
    h.push_str("<h3>Friction groups of this model</h3>\n");
    h.push_str(doc.groups);
    h.push('\n');

    h.push_str("<h2>Stick, slip and events</h2>\n");
    h.push_str(
        "<p>Between events every sign in the equations (the slip direction of each group and, with \
         rigid contact, the flank of N) is held by the mode, so that the right-hand side is smooth. \
         For a group with velocity u, u̇₊ is the acceleration if it slipped forward with its \
         breakaway forces opposing forward motion, u̇₋ likewise backward. The events below are \
         located inside a communication step on the dense output of the integrator (Dormand–Prince \
         8(5,3) at tolerances of 1e-6 and below, the default 1e-8 included; Dormand–Prince 5(4) \
         above) by a bracketing root finder; the integrator restarts at each event with the new \
         mode, and no step integrates across a discontinuity of the right-hand side. Output \
         <code>events</code> counts them.</p>\n",
    );
    h.push_str(
        "<table>\n<tr><th>event</th><th>function that crosses zero</th><th>then</th></tr>\n",
    );
    for e in doc.events {
        let (what, function, then) = e.row();
        let _ = writeln!(
            h,
            "<tr><td>{what}</td><td>{function}</td><td>{then}</td></tr>"
        );
    }
    h.push_str("</table>\n");

    h.push_str("<h2>Misprints of the book that the FMU corrects</h2>\n");
    if doc.corrections.is_empty() {
        h.push_str(
            "<p>None known for this model: the printed equations agree with the generic form.</p>\n",
        );
    } else {
        h.push_str("<div class=\"note\">\n");
        h.push_str(doc.corrections);
        h.push_str("\n</div>\n");
    }

    h.push_str("<h2>Variables</h2>\n");
    h.push_str(
        "<p>In the order of <code>modelDescription.xml</code>. SI units throughout. \
         A blank <i>initial</i> is the FMI default for the causality (inputs have none).</p>\n",
    );
    h.push_str(
        "<table class=\"vars\">\n<tr><th>#</th><th>name</th><th>value ref.</th><th>type</th>\
         <th>causality</th><th>variability</th><th>initial</th><th>start</th><th>unit</th>\
         <th>description</th></tr>\n",
    );
    for (i, v) in vars.iter().enumerate() {
        let ty = match v.declared_type {
            Some(d) => format!("{} {}", type_name(v.ty), escape(d)),
            None => type_name(v.ty).to_string(),
        };
        let _ = writeln!(
            h,
            "<tr><td class=\"num\">{}</td><td><code>{}</code></td><td class=\"num\">{}</td>\
             <td>{ty}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"num\">{}</td><td>{}</td>\
             <td>{}</td></tr>",
            i + 1,
            escape(v.name),
            v.vr,
            causality_name(v.causality),
            variability_name(v.variability),
            v.initial.map(initial_name).unwrap_or(""),
            start_cell(v),
            v.unit.map(escape).unwrap_or_default(),
            escape(v.description)
        );
    }
    h.push_str("</table>\n");

    let enums = enumerations(kind);
    if !enums.is_empty() {
        h.push_str("<h3>Enumeration types</h3>\n");
        for e in enums {
            let _ = writeln!(
                h,
                "<p><b>{}</b>: {}</p>\n<table>\n<tr><th>value</th><th>item</th><th>meaning</th></tr>",
                escape(e.name),
                escape(e.description)
            );
            for it in e.items {
                let _ = writeln!(
                    h,
                    "<tr><td class=\"num\">{}</td><td><code>{}</code></td><td>{}</td></tr>",
                    it.value,
                    escape(it.name),
                    escape(it.description)
                );
            }
            h.push_str("</table>\n");
        }
    }

    h.push_str("<h2>Using the FMU</h2>\n");
    h.push_str("<h3>Co-Simulation capabilities</h3>\n<table>\n");
    for (name, value) in CO_SIMULATION_FLAGS {
        let _ = writeln!(h, "<tr><td><code>{name}</code></td><td>{value}</td></tr>");
    }
    h.push_str("</table>\n<h3>Default experiment</h3>\n<p>");
    let parts: Vec<String> = DEFAULT_EXPERIMENT
        .iter()
        .map(|(n, v)| format!("<code>{n}</code> = {v}"))
        .collect();
    h.push_str(&parts.join(", "));
    h.push_str("</p>\n<h3>Log categories</h3>\n<table>\n");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td></tr>",
            escape(name),
            escape(description)
        );
    }
    h.push_str("</table>\n");

    let _ = writeln!(
        h,
        "<footer>Generated by {} from the variable table. GUID <code>{}</code>.</footer>\n\
         </body>\n</html>",
        escape(GENERATION_TOOL),
        escape(def.guid)
    );
    h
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
            let html = render_documentation(k);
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
