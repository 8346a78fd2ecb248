// Numeric loops here index several parallel arrays at once; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

//! Build script: turns `models.toml`, the one source of truth for the FMUs'
//! interfaces, into Rust (`$OUT_DIR/model_table.rs`, included by `src/table.rs`).
//!
//! The GUID of each model is a hash of everything in the table that the model exposes, so that a
//! change of the interface changes the GUID and an FMU packaged from an older table is refused by
//! `fmi2Instantiate`; the FMI 3.0 instantiation token is the same hash over the FMI 3.0
//! interface (with the variables only FMI 3.0 declares), refused likewise by
//! `fmi3Instantiate*`.

use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(Deserialize)]
struct Table {
    model: Vec<Model>,
    variable: Vec<Variable>,
    selector: Vec<Selector>,
}

#[derive(Deserialize)]
struct Model {
    kind: String,
    identifier: String,
    section: String,
    title: String,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum Models {
    All(String),
    List(Vec<String>),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum StartValue {
    Bool(bool),
    Int(i64),
    Real(f64),
}

#[derive(Deserialize)]
struct Variable {
    name: String,
    vr: u32,
    #[serde(rename = "type")]
    ty: String,
    causality: String,
    variability: String,
    initial: Option<String>,
    start: Option<StartValue>,
    min: Option<StartValue>,
    max: Option<StartValue>,
    unit: Option<String>,
    description: String,
    selector: Option<String>,
    /// Outputs: the inputs the output depends on at an instant (Model Exchange), by name
    #[serde(default)]
    depends: Vec<String>,
    models: Models,
    /// Only in the FMI 3.0 description (the independent time, the event indicators)
    #[serde(default)]
    fmi3_only: bool,
    /// The description in the FMI 3.0 model description, where FMI 2.0's names a function
    /// whose FMI 3.0 counterpart behaves otherwise
    fmi3_description: Option<String>,
}

#[derive(Deserialize)]
struct Selector {
    name: String,
    description: String,
    items: Vec<SelectorItem>,
}

#[derive(Deserialize)]
struct SelectorItem {
    name: String,
    value: i32,
    description: String,
}

fn camel(s: &str) -> String {
    let mut out = String::new();
    let mut up = true;
    for ch in s.chars() {
        if ch == '_' {
            up = true;
        } else if up {
            out.extend(ch.to_uppercase());
            up = false;
        } else {
            out.push(ch);
        }
    }
    out
}

/// FNV-1a, 64 bit, with a seed: two of them make the 128 bits of a GUID. A cryptographic hash is
/// not needed: the GUID only has to change when the interface does.
fn fnv(seed: u64, data: &[u8]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64 ^ seed;
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn fail(msg: String) -> ! {
    panic!("crates/models/models.toml: {msg}");
}

fn main() {
    let src = PathBuf::from("models.toml");
    println!("cargo:rerun-if-changed={}", src.display());
    println!("cargo:rerun-if-changed=build.rs");

    let text = std::fs::read_to_string(&src).unwrap_or_else(|e| fail(format!("{e}")));
    let table: Table = toml::from_str(&text).unwrap_or_else(|e| fail(format!("{e}")));

    let kinds: Vec<&str> = table.model.iter().map(|m| m.kind.as_str()).collect();
    let kind_index: BTreeMap<&str, usize> =
        kinds.iter().enumerate().map(|(i, k)| (*k, i)).collect();
    let selectors: BTreeMap<&str, &Selector> = table
        .selector
        .iter()
        .map(|e| (e.name.as_str(), e))
        .collect();

    // Checks that the XML schema and the FMI rules cannot express but the Rust side relies on.
    let mut by_name: BTreeMap<&str, (u32, &str)> = BTreeMap::new();
    let mut per_model_names: BTreeSet<(usize, &str)> = BTreeSet::new();
    let mut masks = Vec::new();
    for v in &table.variable {
        let mask: u32 = match &v.models {
            Models::All(s) if s == "all" => (1u32 << kinds.len()) - 1,
            Models::All(s) => fail(format!(
                "variable {}: models = \"{s}\" (use \"all\" or a list)",
                v.name
            )),
            Models::List(l) => l.iter().fold(0, |acc, k| {
                let i = kind_index
                    .get(k.as_str())
                    .unwrap_or_else(|| fail(format!("variable {}: unknown model {k}", v.name)));
                acc | (1 << i)
            }),
        };
        if let Some((vr, ty)) = by_name.insert(&v.name, (v.vr, &v.ty)) {
            if vr != v.vr || ty != v.ty {
                fail(format!(
                    "variable {} appears with two value references or types",
                    v.name
                ));
            }
        }
        for i in 0..kinds.len() {
            if mask & (1 << i) != 0 && !per_model_names.insert((i, &v.name)) {
                fail(format!(
                    "variable {} appears twice in model {}",
                    v.name, kinds[i]
                ));
            }
        }
        if let Some(sel) = &v.selector {
            let Some(def) = selectors.get(sel.as_str()) else {
                fail(format!("variable {}: unknown selector {sel}", v.name));
            };
            if v.ty != "Integer" || v.min.is_some() || v.max.is_some() {
                fail(format!(
                    "variable {}: a selector is an Integer whose min and max come from its items",
                    v.name
                ));
            }
            let values: Vec<i32> = def.items.iter().map(|it| it.value).collect();
            let (lo, hi) = (values.iter().min(), values.iter().max());
            let contiguous = lo
                .zip(hi)
                .is_some_and(|(l, h)| (*l..=*h).all(|x| values.contains(&x)));
            if !contiguous || values.len() != def.items.len() {
                fail(format!(
                    "selector {sel}: the item values must be distinct and without gaps"
                ));
            }
        }
        let number = |x: &StartValue| match x {
            StartValue::Bool(_) => None,
            StartValue::Int(i) => Some(*i as f64),
            StartValue::Real(r) => Some(*r),
        };
        let (lo, hi, st) = (
            v.min.as_ref().and_then(number),
            v.max.as_ref().and_then(number),
            v.start.as_ref().and_then(number),
        );
        if (v.min.is_some() && lo.is_none()) || (v.max.is_some() && hi.is_none()) {
            fail(format!("variable {}: min and max must be numbers", v.name));
        }
        if lo.zip(hi).is_some_and(|(l, h)| l > h)
            || lo.zip(st).is_some_and(|(l, s)| s < l)
            || hi.zip(st).is_some_and(|(h, s)| s > h)
        {
            fail(format!(
                "variable {}: min <= start <= max does not hold",
                v.name
            ));
        }
        if v.fmi3_only && v.fmi3_description.is_some() {
            fail(format!(
                "variable {}: an FMI 3.0 variable has one description",
                v.name
            ));
        }
        if !v.depends.is_empty() && v.causality != "output" {
            fail(format!(
                "variable {}: only outputs declare the inputs they depend on",
                v.name
            ));
        }
        masks.push(mask);
    }
    for v in &table.variable {
        for d in &v.depends {
            let input = table
                .variable
                .iter()
                .any(|u| u.name == *d && u.causality == "input");
            if !input {
                fail(format!(
                    "variable {}: depends on {d}, which is not an input",
                    v.name
                ));
            }
        }
    }
    let mut vrs = BTreeMap::new();
    for (name, (vr, _)) in &by_name {
        if let Some(other) = vrs.insert(*vr, *name) {
            fail(format!("value reference {vr} used by {other} and {name}"));
        }
    }

    let mut out = String::new();
    out.push_str("// @generated by crates/models/build.rs from models.toml. Do not edit.\n\n");

    // Model kinds.
    out.push_str("/// The models of the table, in table order.\n");
    out.push_str(
        "#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]\n#[repr(u8)]\npub enum ModelKind {\n",
    );
    for m in &table.model {
        let _ = writeln!(
            out,
            "    /// {} (book {})\n    {},",
            m.title, m.section, m.kind
        );
    }
    out.push_str("}\n\n");
    out.push_str("impl ModelKind {\n    /// Every model, in table order.\n    pub const ALL: &'static [ModelKind] = &[");
    for m in &table.model {
        let _ = write!(out, "ModelKind::{}, ", m.kind);
    }
    out.push_str("];\n}\n\n");

    // Value references.
    out.push_str(
        "/// Value references, one per variable name, shared by every model that has it.\n",
    );
    out.push_str("pub mod vr {\n");
    for (name, (vr, _)) in &by_name {
        let _ = writeln!(
            out,
            "    /// `{name}`\n    pub const {}: u32 = {vr};",
            name.to_uppercase()
        );
    }
    out.push_str("}\n\n");
    let max_vr = vrs.keys().max().copied().unwrap_or(0);
    let _ = writeln!(
        out,
        "/// The largest value reference in the table.\npub const MAX_VR: u32 = {max_vr};\n"
    );

    // Selectors.
    out.push_str("/// The value lists of the Integer selectors.\npub static SELECTORS: &[SelectorDef] = &[\n");
    for e in &table.selector {
        let _ = write!(
            out,
            "    SelectorDef {{ name: {:?}, description: {:?}, items: &[",
            e.name, e.description
        );
        for it in &e.items {
            let _ = write!(
                out,
                "SelectorItem {{ name: {:?}, value: {}, description: {:?} }}, ",
                it.name, it.value, it.description
            );
        }
        out.push_str("] },\n");
    }
    out.push_str("];\n\n");
    for e in &table.selector {
        let _ = writeln!(
            out,
            "/// Values of the selector `{}`.\n#[allow(non_upper_case_globals)]\npub mod {} {{",
            e.name,
            e.name.to_lowercase()
        );
        for it in &e.items {
            let _ = writeln!(
                out,
                "    /// {}\n    pub const {}: i32 = {};",
                it.description,
                it.name.to_uppercase(),
                it.value
            );
        }
        out.push_str("}\n\n");
    }

    // Variables.
    // (lead_angle's max is π/2 as the table writes it)
    out.push_str("/// Every row of the variable table (a name may have one row per group of models).\n#[allow(clippy::approx_constant)]\npub static VARIABLES: &[VarDef] = &[\n");
    for (v, mask) in table.variable.iter().zip(&masks) {
        let ty = match v.ty.as_str() {
            "Real" | "Integer" | "Boolean" => v.ty.clone(),
            t => fail(format!("variable {}: unknown type {t}", v.name)),
        };
        let value = |x: &Option<StartValue>, what: &str| match (x, v.ty.as_str()) {
            (None, _) => "None".to_string(),
            (Some(StartValue::Real(x)), "Real") => format!("Some(Start::Real({x:?}))"),
            (Some(StartValue::Int(x)), "Real") => format!("Some(Start::Real({:?}))", *x as f64),
            (Some(StartValue::Int(x)), "Integer") => format!("Some(Start::Integer({x}))"),
            (Some(StartValue::Bool(b)), "Boolean") => format!("Some(Start::Boolean({b}))"),
            _ => fail(format!(
                "variable {}: {what} does not match type {}",
                v.name, v.ty
            )),
        };
        let start = value(&v.start, "start value");
        let selector = v.selector.as_deref().and_then(|s| selectors.get(s));
        let (min, max, description) = match selector {
            Some(sel) => {
                let lo = sel.items.iter().map(|it| it.value).min().unwrap_or(0);
                let hi = sel.items.iter().map(|it| it.value).max().unwrap_or(0);
                let list: Vec<String> = sel
                    .items
                    .iter()
                    .map(|it| format!("{} = {}: {}", it.value, it.name, it.description))
                    .collect();
                (
                    format!("Some(Start::Integer({lo}))"),
                    format!("Some(Start::Integer({hi}))"),
                    format!("{} Values: {}.", v.description, list.join("; ")),
                )
            }
            None => (
                value(&v.min, "min"),
                value(&v.max, "max"),
                v.description.clone(),
            ),
        };
        let initial = match v.initial.as_deref() {
            None => "None".to_string(),
            Some(s @ ("exact" | "approx" | "calculated")) => format!("Some(Initial::{})", camel(s)),
            Some(s) => fail(format!("variable {}: initial = {s}", v.name)),
        };
        let causality = match v.causality.as_str() {
            s @ ("parameter"
            | "calculatedParameter"
            | "input"
            | "output"
            | "local"
            | "independent") => {
                let mut c = camel(s);
                c.replace_range(0..1, &c[0..1].to_uppercase());
                c
            }
            s => fail(format!("variable {}: causality = {s}", v.name)),
        };
        let variability = match v.variability.as_str() {
            s @ ("constant" | "fixed" | "tunable" | "discrete" | "continuous") => camel(s),
            s => fail(format!("variable {}: variability = {s}", v.name)),
        };
        let depends: Vec<String> = v
            .depends
            .iter()
            .filter_map(|d| by_name.get(d.as_str()).map(|(vr, _)| vr.to_string()))
            .collect();
        let _ = writeln!(
            out,
            "    VarDef {{ name: {:?}, vr: {}, ty: VarType::{ty}, causality: Causality::{causality}, variability: Variability::{variability}, initial: {initial}, start: {start}, min: {min}, max: {max}, unit: {:?}, description: {description:?}, selector: {:?}, depends: &[{}], models: {mask:#x}, fmi3_only: {}, fmi3_description: {:?} }},",
            v.name, v.vr, v.unit, v.selector, depends.join(", "), v.fmi3_only, v.fmi3_description
        );
    }
    out.push_str("];\n\n");

    // Models, with their GUIDs.
    out.push_str(
        "/// The models, in table order, with their GUIDs.\npub static MODELS: &[ModelDef] = &[\n",
    );
    for (i, m) in table.model.iter().enumerate() {
        // FMI 2.0's GUID: the interface without the variables of FMI 3.0 only; FMI 3.0's
        // instantiation token: the same hash with those variables and other seeds
        let mut fingerprint = format!("{}|{}|", m.identifier, m.section);
        let mut fingerprint3 = String::new();
        for (v, mask) in table.variable.iter().zip(&masks) {
            if mask & (1 << i) != 0 {
                let start = match &v.start {
                    None => String::new(),
                    Some(StartValue::Bool(b)) => b.to_string(),
                    Some(StartValue::Int(x)) => x.to_string(),
                    Some(StartValue::Real(x)) => format!("{x:?}"),
                };
                let bound = |x: &Option<StartValue>| match x {
                    None => String::new(),
                    Some(StartValue::Bool(b)) => b.to_string(),
                    Some(StartValue::Int(x)) => x.to_string(),
                    Some(StartValue::Real(x)) => format!("{x:?}"),
                };
                let part = if v.fmi3_only {
                    &mut fingerprint3
                } else {
                    &mut fingerprint
                };
                let _ = write!(
                    part,
                    "{}:{}:{}:{}:{}:{:?}:{start}:{}:{}:{:?}:{:?}:{:?};",
                    v.name,
                    v.vr,
                    v.ty,
                    v.causality,
                    v.variability,
                    v.initial,
                    bound(&v.min),
                    bound(&v.max),
                    v.unit,
                    v.selector,
                    v.depends
                );
            }
        }
        let uuid = |a: u64, b: u64| {
            format!(
                "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
                a >> 32,
                (a >> 16) & 0xffff,
                a & 0xffff,
                b >> 48,
                b & 0xffff_ffff_ffff
            )
        };
        let guid = uuid(
            fnv(0x5eed_0001, fingerprint.as_bytes()),
            fnv(0x5eed_0002, fingerprint.as_bytes()),
        );
        let whole = format!("{fingerprint}|fmi3|{fingerprint3}");
        let token = uuid(
            fnv(0x5eed_0003, whole.as_bytes()),
            fnv(0x5eed_0004, whole.as_bytes()),
        );
        let _ = writeln!(
            out,
            "    ModelDef {{ kind: ModelKind::{}, identifier: {:?}, section: {:?}, title: {:?}, guid: {:?}, token: {:?} }},",
            m.kind, m.identifier, m.section, m.title, guid, token
        );
    }
    out.push_str("];\n");

    let dest =
        PathBuf::from(std::env::var("OUT_DIR").unwrap_or_else(|e| fail(format!("OUT_DIR: {e}"))))
            .join("model_table.rs");
    std::fs::write(&dest, out).unwrap_or_else(|e| fail(format!("writing {}: {e}", dest.display())));
}
