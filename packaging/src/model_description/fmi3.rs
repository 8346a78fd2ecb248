//! The FMI 3.0 `modelDescription.xml` of each model, from the same table as FMI 2.0's
//! ([`render`](super::render)): the same metadata, units, log categories, default experiment
//! and variables (with the same names, units, display units and bounds), in FMI 3.0's schema:
//!
//! - the variables are `<Float64>`, `<Int32>` and `<Boolean>` elements, with those of FMI 3.0
//!   only (the independent `time`, the event indicators `event_indicator_<i>`); the continuous
//!   inputs and outputs are `intermediateUpdate="true"` (what the intermediate-update callback
//!   may read and set); a state derivative's `derivative` is its state's value reference;
//! - `<ModelStructure>` lists, by value reference, the outputs with their dependencies, the
//!   continuous-state derivatives, the initial unknowns with theirs (FMI 2.0's rules:
//!   [`output_dependencies`], [`initial_unknown_dependencies`]) and the event
//!   indicators;
//! - `<CoSimulation>` declares event mode, early return and the intermediate update
//!   ([`CO_SIMULATION_FLAGS`]); FMI 2.0's input derivatives (`canInterpolateInputs`) have no
//!   FMI 3.0 counterpart here: an input is held over a step, or set at each intermediate update.

use super::{
    escape, initial_unknown_dependencies, initial_unknown_indices, model_variables,
    output_dependencies, output_indices, presentation, start_text, AUTHOR, COPYRIGHT,
    GENERATION_TOOL, LICENSE,
};
use leadscrew_models::table::{Causality, VarDef, VarType};
use leadscrew_models::ModelKind;
use std::fmt::Write as _;

/// The attributes of `<CoSimulation>` besides `modelIdentifier`, in the order written.
pub const CO_SIMULATION_FLAGS: &[(&str, &str)] = &[
    ("needsExecutionTool", "false"),
    ("canBeInstantiatedOnlyOncePerProcess", "false"),
    ("canGetAndSetFMUState", "true"),
    ("canSerializeFMUState", "true"),
    ("providesDirectionalDerivatives", "false"),
    ("providesAdjointDerivatives", "false"),
    ("providesPerElementDependencies", "false"),
    ("canHandleVariableCommunicationStepSize", "true"),
    ("maxOutputDerivativeOrder", "1"),
    ("providesIntermediateUpdate", "true"),
    ("mightReturnEarlyFromDoStep", "true"),
    ("canReturnEarlyAfterIntermediateUpdate", "true"),
    ("hasEventMode", "true"),
    ("providesEvaluateDiscreteStates", "false"),
];

/// The attributes of `<ModelExchange>` besides `modelIdentifier`, in the order written.
pub const MODEL_EXCHANGE_FLAGS: &[(&str, &str)] = &[
    ("needsExecutionTool", "false"),
    ("canBeInstantiatedOnlyOncePerProcess", "false"),
    ("canGetAndSetFMUState", "true"),
    ("canSerializeFMUState", "true"),
    ("providesDirectionalDerivatives", "false"),
    ("providesAdjointDerivatives", "false"),
    ("providesPerElementDependencies", "false"),
    // fmi3CompletedIntegratorStep stores the indicators and asks for event mode where the
    // importer's step left the mode's domain
    ("needsCompletedIntegratorStep", "true"),
    ("providesEvaluateDiscreteStates", "false"),
];

/// The model's variables of FMI 3.0, in `<ModelVariables>` order (the table's).
pub fn model_variables_fmi3(kind: ModelKind) -> Vec<&'static VarDef> {
    kind.variables_fmi3().collect()
}

/// The element name of a base type in FMI 3.0.
pub fn element(t: VarType) -> &'static str {
    match t {
        VarType::Real => "Float64",
        VarType::Integer => "Int32",
        VarType::Boolean => "Boolean",
    }
}

/// FMI 2.0's 1-based indices (of `model_variables`) as value references, space-separated.
fn vrs_of(kind: ModelKind, indices: &[usize]) -> String {
    let vars = model_variables(kind);
    indices
        .iter()
        .filter_map(|&i| vars.get(i - 1).map(|v| v.vr.to_string()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The complete FMI 3.0 `modelDescription.xml` of the model.
pub fn render_fmi3(kind: ModelKind) -> String {
    let def = kind.def();
    let mut x = String::new();
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x.push_str("<fmiModelDescription\n");
    let _ = writeln!(x, "  fmiVersion=\"3.0\"");
    let _ = writeln!(x, "  modelName=\"{}\"", escape(def.identifier));
    let _ = writeln!(x, "  instantiationToken=\"{}\"", escape(def.token));
    let _ = writeln!(x, "  description=\"{}\"", escape(def.title));
    let _ = writeln!(x, "  author=\"{}\"", escape(AUTHOR));
    let _ = writeln!(x, "  version=\"{}\"", escape(env!("CARGO_PKG_VERSION")));
    let _ = writeln!(x, "  copyright=\"{}\"", escape(COPYRIGHT));
    let _ = writeln!(x, "  license=\"{}\"", escape(LICENSE));
    let _ = writeln!(x, "  generationTool=\"{}\"", escape(GENERATION_TOOL));
    let _ = writeln!(x, "  variableNamingConvention=\"flat\">");

    for (tag, flags) in [
        ("ModelExchange", MODEL_EXCHANGE_FLAGS),
        ("CoSimulation", CO_SIMULATION_FLAGS),
    ] {
        let _ = write!(
            x,
            "\n  <{tag}\n    modelIdentifier=\"{}\"",
            escape(def.identifier)
        );
        for (name, value) in flags {
            let _ = write!(x, "\n    {name}=\"{value}\"");
        }
        x.push_str("/>\n");
    }

    let units: std::collections::BTreeSet<&str> = model_variables_fmi3(kind)
        .iter()
        .filter_map(|v| v.unit)
        .collect();
    super::unit_categories_experiment(&mut x, units);

    let states = leadscrew_models::model_exchange::states(kind);
    x.push_str("\n  <ModelVariables>\n");
    for v in model_variables_fmi3(kind) {
        let _ = write!(
            x,
            "    <{}\n      name=\"{}\"\n      valueReference=\"{}\"",
            element(v.ty),
            escape(v.name),
            v.vr
        );
        let description = v.description_fmi3();
        if !description.is_empty() {
            let _ = write!(x, "\n      description=\"{}\"", escape(description));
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
        let shown = v.unit.and_then(presentation);
        if let Some(q) = shown.and_then(|p| p.quantity) {
            let _ = write!(x, "\n      quantity=\"{}\"", escape(q));
        }
        if let Some(u) = v.unit {
            let _ = write!(x, "\n      unit=\"{}\"", escape(u));
        }
        if let Some((d, _)) = shown.and_then(|p| p.display) {
            let _ = write!(x, "\n      displayUnit=\"{}\"", escape(d));
        }
        if let Some(s) = v.start {
            let _ = write!(x, "\n      start=\"{}\"", escape(&start_text(s)));
        }
        if let Some(s) = v.min {
            let _ = write!(x, "\n      min=\"{}\"", escape(&start_text(s)));
        }
        if let Some(s) = v.max {
            let _ = write!(x, "\n      max=\"{}\"", escape(&start_text(s)));
        }
        if let Some(s) = states.iter().find(|s| s.derivative == v.vr) {
            let _ = write!(x, "\n      derivative=\"{}\"", s.state);
        }
        if v.intermediate_update() {
            x.push_str("\n      intermediateUpdate=\"true\"");
        }
        x.push_str("/>\n");
    }
    x.push_str("  </ModelVariables>\n");

    x.push_str("\n  <ModelStructure>\n");
    let vars = model_variables(kind);
    for i in output_indices(kind) {
        let deps = vrs_of(kind, &output_dependencies(kind, vars[i - 1]));
        let _ = writeln!(
            x,
            "    <Output valueReference=\"{}\" dependencies=\"{deps}\"/>",
            vars[i - 1].vr
        );
    }
    for s in &states {
        let _ = writeln!(
            x,
            "    <ContinuousStateDerivative valueReference=\"{}\"/>",
            s.derivative
        );
    }
    let deps = vrs_of(kind, &initial_unknown_dependencies(kind));
    for i in initial_unknown_indices(kind) {
        let _ = writeln!(
            x,
            "    <InitialUnknown valueReference=\"{}\" dependencies=\"{deps}\"/>",
            vars[i - 1].vr
        );
    }
    for v in model_variables_fmi3(kind) {
        if v.fmi3_only && v.causality == Causality::Local {
            let _ = writeln!(x, "    <EventIndicator valueReference=\"{}\"/>", v.vr);
        }
    }
    x.push_str("  </ModelStructure>\n\n</fmiModelDescription>\n");
    x
}

/// The FMI 2.0 archive's documentation page, for the FMI 3.0 archive of the same model: the
/// heading says FMI 3.0, and a paragraph under it names what differs (the functions' FMI 3.0
/// names, the variables only FMI 3.0 declares, event mode and the intermediate update); the
/// physics and the variable table are the same.
pub fn documentation_fmi3(html: &str) -> String {
    const HEADING: &str = "FMI 2.0 FMU (Co-Simulation and Model Exchange)";
    const NOTE: &str = "<p><b>FMI 3.0.</b> This is the FMI 3.0 archive of the model \
(Co-Simulation and Model Exchange); the library is the one of the FMI 2.0 archive, and the \
page speaks of FMI 2.0's functions where FMI 3.0's of the same role apply: \
<code>fmi3DoStep</code> for <code>fmi2DoStep</code>, <code>fmi3ExitInitializationMode</code> \
for <code>fmi2ExitInitializationMode</code>, <code>fmi3GetFloat64</code>/<code>fmi3SetFloat64</code> \
for <code>fmi2GetReal</code>/<code>fmi2SetReal</code>. FMI 2.0's input derivatives \
(<code>fmi2SetRealInputDerivatives</code>) have no FMI 3.0 counterpart: an input is held over a \
step, or set at an intermediate update. FMI 3.0 also declares the independent variable \
<code>time</code> and the event indicators <code>event_indicator_1</code>… as variables. With \
event mode and early return, <code>fmi3DoStep</code> returns at every event that changes the \
friction mode, at the event's time.</p>";
    let html = html.replacen(HEADING, "FMI 3.0 FMU (Co-Simulation and Model Exchange)", 1);
    match html.find("<p class=\"sub\">") {
        Some(start) => match html[start..].find("</p>") {
            Some(end) => {
                let at = start + end + "</p>".len();
                format!("{}\n{NOTE}{}", &html[..at], &html[at..])
            }
            None => html,
        },
        None => html,
    }
}
