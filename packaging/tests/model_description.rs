//! Checks the packaged FMUs (`target/fmu/<identifier>.fmu`, written by
//! `cargo run --release -p packaging`) against the variable table, independently of the code that
//! renders them: the XML is parsed back with quick-xml and every attribute is compared with the
//! table's row, the FMI 2.0 rules (model structure, value references, units) are re-derived here,
//! the presentation (quantities, display units and their factors) is written out here once more,
//! and the shared library inside each zip must be the one the packaging built.

use leadscrew_models::table::{
    Causality, Initial, ModelDef, Start, VarDef, VarType, Variability, LOG_CATEGORIES, MODELS,
    SELECTORS,
};
use leadscrew_models::ModelKind;
use packaging::model_description::{render, render_documentation};
use packaging::platform;
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;
use std::collections::{BTreeMap, BTreeSet};
use std::io::Read as _;
use std::path::PathBuf;

// ------------------------------------------------------------------------------ a tiny DOM

#[derive(Debug)]
struct Elem {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Elem>,
}

impl Elem {
    fn attr(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn attr_names(&self) -> BTreeSet<&str> {
        self.attrs.iter().map(|(k, _)| k.as_str()).collect()
    }

    fn child(&self, name: &str) -> Option<&Elem> {
        self.children.iter().find(|c| c.name == name)
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Elem> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

fn elem(e: &BytesStart) -> Elem {
    let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
    let mut attrs = Vec::new();
    for a in e.attributes() {
        let a = a.unwrap_or_else(|err| panic!("bad attribute in <{name}>: {err}"));
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .unescape_value()
            .unwrap_or_else(|err| panic!("bad value of {key} in <{name}>: {err}"))
            .into_owned();
        assert!(
            !attrs.iter().any(|(k, _)| *k == key),
            "attribute {key} twice in <{name}>"
        );
        attrs.push((key, value));
    }
    Elem {
        name,
        attrs,
        children: Vec::new(),
    }
}

fn parse(xml: &str) -> Elem {
    let mut reader = Reader::from_str(xml);
    reader.config_mut().trim_text(true);
    let mut stack: Vec<Elem> = Vec::new();
    let mut root = None;
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) => stack.push(elem(&e)),
            Ok(Event::Empty(e)) => {
                let el = elem(&e);
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            }
            Ok(Event::End(_)) => {
                let el = stack.pop().expect("unbalanced end tag");
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            }
            Ok(Event::Text(t)) => {
                let t = t.unescape().expect("bad text");
                assert!(t.trim().is_empty(), "unexpected text {t:?}");
            }
            Ok(Event::Eof) => break,
            Ok(Event::Decl(_) | Event::Comment(_)) => {}
            Ok(other) => panic!("unexpected XML event {other:?}"),
            Err(e) => panic!("XML error at {}: {e}", reader.error_position()),
        }
    }
    assert!(stack.is_empty(), "unclosed elements");
    root.expect("no root element")
}

// ------------------------------------------------------------------------------ the FMU files

/// The workspace root: the parent of the packaging crate.
fn root_dir() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.parent().map(PathBuf::from).unwrap_or(here)
}

fn target_dir() -> PathBuf {
    match std::env::var_os("CARGO_TARGET_DIR") {
        Some(d) if !d.is_empty() => {
            let d = PathBuf::from(d);
            if d.is_absolute() {
                d
            } else {
                root_dir().join(d)
            }
        }
        _ => root_dir().join("target"),
    }
}

struct Fmu {
    files: BTreeMap<String, Vec<u8>>,
}

impl Fmu {
    fn open(m: &ModelDef) -> Fmu {
        let path = target_dir()
            .join("fmu")
            .join(format!("{}.fmu", m.identifier));
        let file = std::fs::File::open(&path).unwrap_or_else(|e| {
            panic!(
                "cannot open {}: {e}\nrun `cargo run --release -p packaging` first",
                path.display()
            )
        });
        let mut zip = zip::ZipArchive::new(file)
            .unwrap_or_else(|e| panic!("{} is not a zip archive: {e}", path.display()));
        let mut files = BTreeMap::new();
        for i in 0..zip.len() {
            let mut f = zip.by_index(i).expect("zip entry");
            let mut bytes = Vec::new();
            f.read_to_end(&mut bytes).expect("reading a zip entry");
            assert!(
                files.insert(f.name().to_string(), bytes).is_none(),
                "{}: entry {} twice",
                path.display(),
                f.name()
            );
        }
        Fmu { files }
    }

    fn text(&self, name: &str) -> &str {
        let bytes = self
            .files
            .get(name)
            .unwrap_or_else(|| panic!("no {name} in the FMU"));
        std::str::from_utf8(bytes).unwrap_or_else(|e| panic!("{name} is not UTF-8: {e}"))
    }
}

// ------------------------------------------------------------------------------ expectations
// Written out here rather than taken from `model_description`, so that the test does not share
// the renderer's mistakes.

fn causality(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

fn variability(v: Variability) -> &'static str {
    match v {
        Variability::Constant => "constant",
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn initial(i: Initial) -> &'static str {
    match i {
        Initial::Exact => "exact",
        Initial::Approx => "approx",
        Initial::Calculated => "calculated",
    }
}

fn type_element(t: VarType) -> &'static str {
    match t {
        VarType::Real => "Real",
        VarType::Integer => "Integer",
        VarType::Boolean => "Boolean",
    }
}

/// The quantity and the display unit (name, factor: display value = factor × SI value) of
/// every unit the table may use: angles in deg, angular speeds in rpm, lengths in mm, speeds in
/// mm/s.
fn expected_presentation(unit: &str) -> (Option<&'static str>, Option<(&'static str, f64)>) {
    let pi = std::f64::consts::PI;
    match unit {
        "1" | "s/m" => (None, None),
        "m" => (Some("Length"), Some(("mm", 1000.0))),
        "m/s" => (Some("Velocity"), Some(("mm/s", 1000.0))),
        "rad" => (Some("Angle"), Some(("deg", 180.0 / pi))),
        "rad/s" => (Some("AngularVelocity"), Some(("rpm", 60.0 / (2.0 * pi)))),
        "kg" => (Some("Mass"), None),
        "kg.m2" => (Some("MomentOfInertia"), None),
        "N" => (Some("Force"), None),
        "N.m" => (Some("Torque"), None),
        "J" => (Some("Energy"), None),
        "N.m/rad" => (Some("RotationalSpringConstant"), None),
        "N.m.s/rad" => (Some("RotationalDampingConstant"), None),
        "N.s/m" => (Some("TranslationalDampingConstant"), None),
        "N/m" => (Some("TranslationalSpringConstant"), None),
        "W" => (Some("Power"), None),
        "m/s2" => (Some("Acceleration"), None),
        "rad/s2" => (Some("AngularAcceleration"), None),
        other => panic!("unit {other} is new: add its presentation to this test"),
    }
}

/// SI exponents (kg, m, s, A, K, mol, cd, rad) of every unit the table may use.
fn expected_base_unit(unit: &str) -> BTreeMap<&'static str, i32> {
    let e: &[(&str, i32)] = match unit {
        "1" => &[],
        "m" => &[("m", 1)],
        "rad" => &[("rad", 1)],
        "kg" => &[("kg", 1)],
        "kg.m2" => &[("kg", 1), ("m", 2)],
        "N" => &[("kg", 1), ("m", 1), ("s", -2)],
        "N.m" | "J" => &[("kg", 1), ("m", 2), ("s", -2)],
        "N.m/rad" => &[("kg", 1), ("m", 2), ("s", -2), ("rad", -1)],
        "N.m.s/rad" => &[("kg", 1), ("m", 2), ("s", -1), ("rad", -1)],
        "N.s/m" => &[("kg", 1), ("s", -1)],
        "N/m" => &[("kg", 1), ("s", -2)],
        "s/m" => &[("m", -1), ("s", 1)],
        "m/s" => &[("m", 1), ("s", -1)],
        "rad/s" => &[("rad", 1), ("s", -1)],
        "rad/s2" => &[("rad", 1), ("s", -2)],
        "m/s2" => &[("m", 1), ("s", -2)],
        "W" => &[("kg", 1), ("m", 2), ("s", -3)],
        other => panic!("unit {other} is new: add its SI exponents to this test"),
    };
    e.iter().copied().collect()
}

/// `initial` in force for the FMI 2.0 rules: given, or the default of the causality.
fn initial_in_force(v: &VarDef) -> Option<Initial> {
    match (v.initial, v.causality) {
        (Some(i), _) => Some(i),
        (None, Causality::Output | Causality::Local | Causality::CalculatedParameter) => {
            Some(Initial::Calculated)
        }
        (None, Causality::Parameter) => Some(Initial::Exact),
        (None, Causality::Input | Causality::Independent) => None,
    }
}

fn parse_f64(s: &str, what: &str) -> f64 {
    match s {
        "INF" => f64::INFINITY,
        "-INF" => f64::NEG_INFINITY,
        _ => s
            .parse()
            .unwrap_or_else(|e| panic!("{what}: {s:?} is not an xs:double: {e}")),
    }
}

// ------------------------------------------------------------------------------ the checks

fn check_variable(id: &str, index: usize, sv: &Elem, v: &VarDef) {
    let what = format!("{id}: variable {index} ({})", v.name);
    assert_eq!(sv.name, "ScalarVariable", "{what}");
    assert_eq!(sv.attr("name"), Some(v.name), "{what}: name");
    assert_eq!(
        sv.attr("valueReference"),
        Some(v.vr.to_string().as_str()),
        "{what}: valueReference"
    );
    assert_eq!(
        sv.attr("description"),
        Some(v.description),
        "{what}: description"
    );
    assert_eq!(
        sv.attr("causality"),
        Some(causality(v.causality)),
        "{what}: causality"
    );
    assert_eq!(
        sv.attr("variability"),
        Some(variability(v.variability)),
        "{what}: variability"
    );
    assert_eq!(
        sv.attr("initial"),
        v.initial.map(initial),
        "{what}: initial"
    );
    let mut allowed: BTreeSet<&str> = [
        "name",
        "valueReference",
        "description",
        "causality",
        "variability",
    ]
    .into();
    if v.initial.is_some() {
        allowed.insert("initial");
    }
    assert_eq!(
        sv.attr_names(),
        allowed,
        "{what}: attributes of <ScalarVariable>"
    );

    assert_eq!(sv.children.len(), 1, "{what}: exactly one type element");
    let t = &sv.children[0];
    assert_eq!(t.name, type_element(v.ty), "{what}: type");
    assert!(
        t.children.is_empty(),
        "{what}: the type element has children"
    );
    assert_eq!(t.attr("declaredType"), None, "{what}: declaredType");
    assert_eq!(t.attr("unit"), v.unit, "{what}: unit");
    if v.causality == Causality::Parameter && v.ty == VarType::Real {
        assert!(v.unit.is_some(), "{what}: a Real parameter without a unit");
    }
    let (quantity, display) = v.unit.map(expected_presentation).unwrap_or((None, None));
    assert_eq!(t.attr("quantity"), quantity, "{what}: quantity");
    assert_eq!(
        t.attr("displayUnit"),
        display.map(|d| d.0),
        "{what}: displayUnit"
    );
    for (key, bound) in [("min", v.min), ("max", v.max)] {
        match (bound, t.attr(key)) {
            (None, None) => {}
            (Some(Start::Real(x)), Some(s)) => {
                assert_eq!(parse_f64(s, &what).to_bits(), x.to_bits(), "{what}: {key}")
            }
            (Some(Start::Integer(i)), Some(s)) => {
                assert_eq!(s.parse::<i64>().ok(), Some(i), "{what}: {key}")
            }
            (expected, got) => panic!("{what}: {key} {got:?}, table has {expected:?}"),
        }
    }
    // FMI 2.0: min <= start <= max
    let num = |x: Option<&str>| {
        x.filter(|_| v.ty != VarType::Boolean)
            .map(|s| parse_f64(s, &what))
    };
    if let (Some(lo), Some(st)) = (num(t.attr("min")), num(t.attr("start"))) {
        assert!(lo <= st, "{what}: start below min");
    }
    if let (Some(hi), Some(st)) = (num(t.attr("max")), num(t.attr("start"))) {
        assert!(st <= hi, "{what}: start above max");
    }
    // A selector: an Integer whose bounds are its first and last value, every value named in
    // the description.
    if let Some(sel) = v.selector {
        let def = SELECTORS
            .iter()
            .find(|e| e.name == sel)
            .unwrap_or_else(|| panic!("{what}: selector {sel} is not in the table"));
        assert_eq!(t.name, "Integer", "{what}: a selector is an Integer");
        let values: Vec<i64> = def.items.iter().map(|it| i64::from(it.value)).collect();
        assert_eq!(
            t.attr("min").and_then(|s| s.parse::<i64>().ok()),
            values.iter().min().copied(),
            "{what}: min of a selector"
        );
        assert_eq!(
            t.attr("max").and_then(|s| s.parse::<i64>().ok()),
            values.iter().max().copied(),
            "{what}: max of a selector"
        );
        let description = sv.attr("description").unwrap_or("");
        for it in def.items {
            assert!(
                description.contains(&format!("{} = {}", it.value, it.name)),
                "{what}: the description does not name the value {} = {}",
                it.value,
                it.name
            );
        }
        if let Some(Start::Integer(s)) = v.start {
            assert!(
                values.contains(&s),
                "{what}: start {s} is none of the values"
            );
        }
    }
    match (v.start, t.attr("start")) {
        (None, None) => {}
        (Some(Start::Real(x)), Some(s)) => {
            let y = parse_f64(s, &what);
            assert!(x.to_bits() == y.to_bits(), "{what}: start {s} is not {x:?}");
        }
        (Some(Start::Integer(i)), Some(s)) => {
            assert_eq!(s.parse::<i64>().ok(), Some(i), "{what}: start {s}");
        }
        (Some(Start::Boolean(b)), Some(s)) => {
            assert_eq!(s, if b { "true" } else { "false" }, "{what}: start");
        }
        (expected, got) => panic!("{what}: start {got:?}, table has {expected:?}"),
    }
    let mut allowed: BTreeSet<&str> = BTreeSet::new();
    for (k, present) in [
        ("quantity", quantity.is_some()),
        ("unit", v.unit.is_some()),
        ("displayUnit", display.is_some()),
        ("start", v.start.is_some()),
        ("min", v.min.is_some()),
        ("max", v.max.is_some()),
        // a state derivative of Model Exchange (checked in `check_model`)
        ("derivative", t.attr("derivative").is_some()),
    ] {
        if present {
            allowed.insert(k);
        }
    }
    assert_eq!(
        t.attr_names(),
        allowed,
        "{what}: attributes of <{}>",
        t.name
    );

    // The FMI 2.0 start-value rule: initial exact/approx and inputs need one, calculated none.
    let needs_start = matches!(initial_in_force(v), Some(Initial::Exact | Initial::Approx))
        || v.causality == Causality::Input;
    assert_eq!(
        v.start.is_some(),
        needs_start,
        "{what}: start value against initial"
    );
}

fn unknown_indices(parent: Option<&Elem>, what: &str) -> Vec<usize> {
    let Some(p) = parent else { return Vec::new() };
    p.children
        .iter()
        .map(|u| {
            assert_eq!(u.name, "Unknown", "{what}");
            let i = u
                .attr("index")
                .unwrap_or_else(|| panic!("{what}: Unknown without index"));
            i.parse()
                .unwrap_or_else(|e| panic!("{what}: index {i}: {e}"))
        })
        .collect()
}

fn check_model(m: &ModelDef) {
    let id = m.identifier;
    let fmu = Fmu::open(m);
    let host = platform::host().expect("the tests run on a platform the packaging knows");
    let so_name = format!("binaries/{}/{id}.{}", host.folder, host.suffix);
    let names: BTreeSet<&str> = fmu.files.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        BTreeSet::from([
            "modelDescription.xml",
            so_name.as_str(),
            "documentation/index.html",
            "documentation/licenses/LICENSE.txt",
        ]),
        "{id}: entries of the zip"
    );
    let license = std::fs::read(root_dir().join("LICENSE")).expect("LICENSE in the repository");
    assert!(
        fmu.files["documentation/licenses/LICENSE.txt"] == license,
        "{id}: the licence shipped is not the repository's LICENSE"
    );

    let xml = fmu.text("modelDescription.xml");
    assert!(
        xml == render(m.kind),
        "{id}: the packaged modelDescription.xml differs from render(): re-run `cargo run --release -p packaging`"
    );
    assert!(
        fmu.text("documentation/index.html")
            == render_documentation(m.kind).unwrap_or_else(|e| panic!("{id}: {e}")),
        "{id}: the packaged documentation differs from render_documentation(): re-run packaging"
    );

    let lib_path = platform::library_path(&target_dir(), &host);
    let lib = std::fs::read(&lib_path).unwrap_or_else(|e| {
        panic!(
            "cannot read {}: {e}\nrun `cargo run --release -p packaging` first",
            lib_path.display()
        )
    });
    assert!(
        fmu.files[&so_name] == lib,
        "{id}: {so_name} is not byte-identical to {}: re-run `cargo run --release -p packaging`",
        lib_path.display()
    );

    let root = parse(xml);
    assert_eq!(root.name, "fmiModelDescription");
    let expected_root: BTreeMap<&str, &str> = BTreeMap::from([
        ("fmiVersion", "2.0"),
        ("modelName", id),
        ("guid", m.guid),
        ("description", m.title),
        ("author", "The leadscrew-fmu authors"),
        ("version", env!("CARGO_PKG_VERSION")),
        ("copyright", "Copyright (c) 2026 The leadscrew-fmu authors"),
        // the workspace's licence (Cargo.toml), whose text is LICENSE
        ("license", env!("CARGO_PKG_LICENSE")),
        (
            "generationTool",
            concat!("leadscrew-fmu ", env!("CARGO_PKG_VERSION")),
        ),
        ("variableNamingConvention", "flat"),
        // the most event functions of one mode (docs/physics.md §6.2): per friction group
        // two Breakaways (three groups), the contact law's two and the end stops' two (§11.5)
        ("numberOfEventIndicators", "10"),
    ]);
    let got_root: BTreeMap<&str, &str> = root
        .attrs
        .iter()
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect();
    assert_eq!(
        got_root, expected_root,
        "{id}: attributes of <fmiModelDescription>"
    );
    assert_eq!(
        ModelKind::from_guid(m.guid),
        Some(m.kind),
        "{id}: GUID not unique"
    );

    let order: Vec<&str> = root.children.iter().map(|c| c.name.as_str()).collect();
    let schema_order = [
        "ModelExchange",
        "CoSimulation",
        "UnitDefinitions",
        "TypeDefinitions",
        "LogCategories",
        "DefaultExperiment",
        "ModelVariables",
        "ModelStructure",
    ];
    let positions: Vec<usize> = order
        .iter()
        .map(|n| {
            schema_order
                .iter()
                .position(|s| s == n)
                .unwrap_or_else(|| panic!("{id}: unexpected <{n}>"))
        })
        .collect();
    assert!(
        positions.windows(2).all(|w| w[0] < w[1]),
        "{id}: element order {order:?}"
    );
    // selectors are Integers: masters that ignore Enumerations (libcosim, ecos) can set them
    assert!(
        root.child("TypeDefinitions").is_none(),
        "{id}: no type definitions (no Enumerations)"
    );
    // <ModelExchange>
    let me = root
        .child("ModelExchange")
        .unwrap_or_else(|| panic!("{id}: no <ModelExchange>"));
    let expected_me: BTreeMap<&str, &str> = BTreeMap::from([
        ("modelIdentifier", id),
        ("needsExecutionTool", "false"),
        ("completedIntegratorStepNotNeeded", "false"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canNotUseMemoryManagementFunctions", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("providesDirectionalDerivative", "false"),
    ]);
    let got_me: BTreeMap<&str, &str> = me
        .attrs
        .iter()
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect();
    assert_eq!(got_me, expected_me, "{id}: attributes of <ModelExchange>");

    // <CoSimulation>
    let cs = root
        .child("CoSimulation")
        .unwrap_or_else(|| panic!("{id}: no <CoSimulation>"));
    let expected_cs: BTreeMap<&str, &str> = BTreeMap::from([
        ("modelIdentifier", id),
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
    ]);
    let got_cs: BTreeMap<&str, &str> = cs
        .attrs
        .iter()
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect();
    assert_eq!(got_cs, expected_cs, "{id}: attributes of <CoSimulation>");

    // <DefaultExperiment>
    let de = root
        .child("DefaultExperiment")
        .unwrap_or_else(|| panic!("{id}: no <DefaultExperiment>"));
    for (k, x) in [
        ("startTime", 0.0),
        ("stopTime", 0.05),
        ("tolerance", 1e-8),
        ("stepSize", 1e-5),
    ] {
        let s = de
            .attr(k)
            .unwrap_or_else(|| panic!("{id}: DefaultExperiment has no {k}"));
        assert_eq!(parse_f64(s, k), x, "{id}: DefaultExperiment {k}");
    }
    assert_eq!(de.attrs.len(), 4, "{id}: attributes of <DefaultExperiment>");

    // <LogCategories>
    let lc = root
        .child("LogCategories")
        .unwrap_or_else(|| panic!("{id}: no <LogCategories>"));
    let got: Vec<(Option<&str>, Option<&str>)> = lc
        .children_named("Category")
        .map(|c| (c.attr("name"), c.attr("description")))
        .collect();
    let expected: Vec<(Option<&str>, Option<&str>)> = LOG_CATEGORIES
        .iter()
        .map(|(n, d)| (Some(*n), Some(*d)))
        .collect();
    assert_eq!(got, expected, "{id}: log categories");
    assert_eq!(
        lc.children.len(),
        LOG_CATEGORIES.len(),
        "{id}: log categories"
    );

    // <ModelVariables>: exactly the table's rows for this model, in table order.
    let table: Vec<&VarDef> = m.kind.variables().collect();
    let mv = root
        .child("ModelVariables")
        .unwrap_or_else(|| panic!("{id}: no <ModelVariables>"));
    assert_eq!(mv.children.len(), table.len(), "{id}: number of variables");
    for (i, (sv, v)) in mv.children.iter().zip(&table).enumerate() {
        check_variable(id, i + 1, sv, v);
    }
    let mut names = BTreeSet::new();
    let mut vrs: BTreeMap<&str, BTreeSet<u32>> = BTreeMap::new();
    for v in &table {
        assert!(names.insert(v.name), "{id}: variable name {} twice", v.name);
        // Value references are per base type.
        let base = match v.ty {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
        };
        assert!(
            vrs.entry(base).or_default().insert(v.vr),
            "{id}: {base} value reference {} twice",
            v.vr
        );
        assert!(
            !(v.ty != VarType::Real && v.variability == Variability::Continuous),
            "{id}: {} is not Real and cannot be continuous",
            v.name
        );
    }

    // <UnitDefinitions>: every unit used is declared, with the right SI exponents; none unused.
    let used: BTreeSet<&str> = table.iter().filter_map(|v| v.unit).collect();
    let ud = root.child("UnitDefinitions");
    let mut declared = BTreeSet::new();
    for u in ud.into_iter().flat_map(|ud| ud.children_named("Unit")) {
        let name = u
            .attr("name")
            .unwrap_or_else(|| panic!("{id}: Unit without name"));
        assert!(declared.insert(name), "{id}: unit {name} declared twice");
        let b = u
            .child("BaseUnit")
            .unwrap_or_else(|| panic!("{id}: unit {name} has no BaseUnit"));
        let got: BTreeMap<&str, i32> = b
            .attrs
            .iter()
            .map(|(k, v)| {
                (
                    k.as_str(),
                    v.parse()
                        .unwrap_or_else(|e| panic!("{id}: {name} {k}={v}: {e}")),
                )
            })
            .filter(|(_, e)| *e != 0)
            .collect();
        assert_eq!(got, expected_base_unit(name), "{id}: BaseUnit of {name}");
        let displays: Vec<(Option<&str>, f64)> = u
            .children_named("DisplayUnit")
            .map(|d| {
                let factor = d.attr("factor").map_or(1.0, |f| parse_f64(f, "factor"));
                assert_eq!(d.attr("offset"), None, "{id}: {name}: no offsets");
                (d.attr("name"), factor)
            })
            .collect();
        match expected_presentation(name).1 {
            None => assert!(displays.is_empty(), "{id}: {name} has display units"),
            Some((dn, f)) => {
                assert_eq!(displays.len(), 1, "{id}: display units of {name}");
                assert_eq!(displays[0].0, Some(dn), "{id}: display unit of {name}");
                let rel = (displays[0].1 - f).abs() / f;
                assert!(
                    rel < 1e-15,
                    "{id}: factor of {dn}: {} != {f}",
                    displays[0].1
                );
            }
        }
    }
    assert_eq!(
        declared, used,
        "{id}: declared units against the units used"
    );

    // <ModelStructure>
    let ms = root
        .child("ModelStructure")
        .unwrap_or_else(|| panic!("{id}: no <ModelStructure>"));
    let outputs = unknown_indices(ms.child("Outputs"), "Outputs");
    let expected_outputs: Vec<usize> = table
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(outputs, expected_outputs, "{id}: ModelStructure/Outputs");
    // Derivatives: the states of docs/physics.md §6.5 by name — the coordinates that have a
    // start value (x only where the threads are compliant), their velocities, the two energies
    // and the motor side's θ_i, θ̇_i — each with its derivative, in the order of the state
    // vector (positions, velocities, energies, θ_i, θ̇_i).
    let derivative_of: BTreeMap<&str, &str> = BTreeMap::from([
        ("theta", "omega"),
        ("x", "v"),
        ("x1", "v1"),
        ("theta2", "omega2"),
        ("omega", "alpha"),
        ("v", "a"),
        ("v1", "a1"),
        ("omega2", "alpha2"),
        ("E_dissipated", "P_dissipated"),
        ("W_input", "P_input"),
        ("theta_i", "omega_i"),
        ("omega_i", "alpha_i"),
    ]);
    let index_of = |name: &str| table.iter().position(|v| v.name == name).map(|i| i + 1);
    let is_state = |name: &str| {
        table.iter().any(|v| {
            v.name == name
                && (matches!(name, "E_dissipated" | "W_input" | "theta_i" | "omega_i")
                    || initial_in_force(v) == Some(Initial::Exact))
        })
    };
    let mut expected_states: Vec<&str> = Vec::new();
    for group in [
        &["theta", "x", "x1", "theta2"][..],
        &["omega", "v", "v1", "omega2"][..],
        &["E_dissipated", "W_input", "theta_i", "omega_i"][..],
    ] {
        expected_states.extend(group.iter().copied().filter(|n| is_state(n)));
    }
    let derivatives = unknown_indices(ms.child("Derivatives"), "Derivatives");
    let expected_derivatives: Vec<usize> = expected_states
        .iter()
        .map(|s| index_of(derivative_of[s]).unwrap_or_else(|| panic!("{id}: no derivative of {s}")))
        .collect();
    assert_eq!(
        derivatives, expected_derivatives,
        "{id}: ModelStructure/Derivatives ({expected_states:?})"
    );
    for (state, d) in expected_states.iter().zip(&derivatives) {
        let t = &mv.children[d - 1].children[0];
        assert_eq!(
            t.attr("derivative").and_then(|s| s.parse::<usize>().ok()),
            index_of(state),
            "{id}: the derivative attribute of {}",
            derivative_of[state]
        );
    }
    let declared: usize = mv
        .children
        .iter()
        .filter(|sv| sv.children[0].attr("derivative").is_some())
        .count();
    assert_eq!(declared, derivatives.len(), "{id}: derivative attributes");
    // Outputs: each depends on every continuous state and on the inputs the table declares for
    // it (Model Exchange: the knowns of Continuous-Time Mode), listed ascending
    let state_index: BTreeSet<usize> = expected_states.iter().filter_map(|s| index_of(s)).collect();
    for u in ms.child("Outputs").map_or(&[][..], |o| &o.children[..]) {
        let k: usize = u.attr("index").and_then(|i| i.parse().ok()).expect("index");
        let v = table[k - 1];
        let mut want = state_index.clone();
        for d in v.depends {
            let name = table
                .iter()
                .find(|w| w.vr == *d)
                .map(|w| w.name)
                .expect("input");
            want.insert(index_of(name).expect("input index"));
        }
        let want: Vec<String> = want.iter().map(usize::to_string).collect();
        assert_eq!(
            u.attr("dependencies"),
            Some(want.join(" ").as_str()),
            "{id}: the dependencies of output {}",
            v.name
        );
    }
    let of_states: BTreeSet<usize> = expected_states
        .iter()
        .flat_map(|s| [index_of(s), index_of(derivative_of[s])])
        .flatten()
        .collect();

    let initial_unknowns = unknown_indices(ms.child("InitialUnknowns"), "InitialUnknowns");
    let expected_initial: Vec<usize> = table
        .iter()
        .enumerate()
        .filter(|(i, v)| {
            let approx_or_calculated = matches!(
                initial_in_force(v),
                Some(Initial::Approx | Initial::Calculated)
            );
            (v.causality == Causality::Output && approx_or_calculated)
                || v.causality == Causality::CalculatedParameter
                || (of_states.contains(&(i + 1)) && approx_or_calculated)
        })
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(
        initial_unknowns, expected_initial,
        "{id}: ModelStructure/InitialUnknowns"
    );
    // (the Model Exchange <Derivatives> declare no dependencies: each depends on the states and
    // the inputs, the default)
    for u in ms
        .children
        .iter()
        .filter(|c| c.name != "Derivatives")
        .flat_map(|c| c.children.iter())
    {
        assert_eq!(
            u.attr_names(),
            BTreeSet::from(["index", "dependencies"]),
            "{id}: attributes of <Unknown>"
        );
    }
    // InitialUnknowns: the dependencies are knowns of Initialization Mode (FMI 2.0, 2.2.8:
    // inputs and variables with initial = exact), ascending, each once. Which knowns an
    // initial unknown really depends on is checked by perturbation (tests/model_structure.rs).
    for u in ms
        .child("InitialUnknowns")
        .into_iter()
        .flat_map(|o| o.children.iter())
    {
        let deps: Vec<usize> = u
            .attr("dependencies")
            .unwrap_or("")
            .split_whitespace()
            .map(|d| {
                d.parse()
                    .unwrap_or_else(|e| panic!("{id}: dependency {d}: {e}"))
            })
            .collect();
        assert!(
            deps.windows(2).all(|w| w[0] < w[1]),
            "{id}: dependencies not ascending"
        );
        for d in deps {
            let v = table
                .get(d.wrapping_sub(1))
                .unwrap_or_else(|| panic!("{id}: dependency {d} is no variable"));
            assert!(
                v.causality == Causality::Input
                    || (initial_in_force(v) == Some(Initial::Exact)
                        && v.causality != Causality::Independent),
                "{id}: dependency {d} ({}) is no known of Initialization Mode",
                v.name
            );
        }
    }

    // The documentation lists every variable.
    let html = fmu.text("documentation/index.html");
    for v in &table {
        assert!(
            html.contains(&format!("<code>{}</code>", v.name)),
            "{id}: documentation lacks {}",
            v.name
        );
    }
    assert!(
        html.contains(m.section),
        "{id}: documentation lacks the book section"
    );
}

#[test]
fn packaged_fmus_match_the_table() {
    // it checks the shipped files: skipped (with a message) where packaging has not run, and
    // required under tests/run
    if leadscrew_testkit::paths::packaged_fmu_or_skip(
        ModelKind::Basic,
        "packaged_fmus_match_the_table",
    )
    .is_none()
    {
        return;
    }
    assert_eq!(MODELS.len(), ModelKind::ALL.len());
    for m in MODELS {
        check_model(m);
    }
}

#[test]
fn guids_are_unique() {
    let guids: BTreeSet<&str> = MODELS.iter().map(|m| m.guid).collect();
    assert_eq!(guids.len(), MODELS.len());
    let ids: BTreeSet<&str> = MODELS.iter().map(|m| m.identifier).collect();
    assert_eq!(ids.len(), MODELS.len());
}

#[test]
fn rendered_xml_parses_for_every_model() {
    // Independent of the packaged files: catches a renderer that produces malformed XML even
    // before packaging.
    for &k in ModelKind::ALL {
        let root = parse(&render(k));
        assert_eq!(root.attr("guid"), Some(k.def().guid));
    }
}
