//! Everything a model of the table needs before it can be packaged, checked for each of
//! `ModelKind::ALL`, so that a model added to `crates/models/models.toml` fails here (or does not
//! compile) until every place that must know it does. The README's recipe "To add a model
//! variant" lists the same places.
//!
//! The compiler already refuses a new `ModelKind` without its arm in the exhaustive matches of
//! `leadscrew_models::defs::model` (its file in `crates/models/src/models/`),
//! `packaging::model_description::model_template` (its documentation template) and
//! `schematic.rs` (its drawing); `crates/models/tests/every_model.rs` checks its data and its
//! coordinates. This file checks what the page of the model renders, and the places outside the
//! crates' code that list the models by name and that no compiler sees: the fuzz
//! seeds, the README, docs/physics.md and the Rust physics tests. Those are text checks, each
//! with a message that says what to add where.

use leadscrew_models::defs;
use leadscrew_models::table::Causality;
use leadscrew_models::ModelKind;
use packaging::model_description::{model_template, render, render_documentation, schematic};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The workspace root: the parent of the packaging crate.
fn root() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.parent().map(Path::to_path_buf).unwrap_or(here.into())
}

fn read(relative: &str) -> String {
    let path = root().join(relative);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The text between `start` (inclusive) and the first `end` after it, in `file`.
fn between<'a>(text: &'a str, start: &str, end: &str, file: &str) -> &'a str {
    let i = text
        .find(start)
        .unwrap_or_else(|| panic!("{file}: no `{start}` (if the list is gone, drop this check)"));
    let j = text[i..]
        .find(end)
        .unwrap_or_else(|| panic!("{file}: `{start}` without `{end}`"));
    &text[i..i + j]
}

#[test]
fn every_model_has_its_documentation_and_schematic() {
    for &kind in ModelKind::ALL {
        let id = kind.def().identifier;
        let (name, _) = model_template(kind);
        assert_eq!(name, format!("models/{id}.html"), "{id}: template name");
        let html = render_documentation(kind)
            .unwrap_or_else(|e| panic!("{id}: packaging/templates/{name} does not render: {e}"));
        for v in kind.variables() {
            assert!(
                html.contains(&format!("<code>{}</code>", v.name)),
                "{id}: the documentation lacks the variable {}",
                v.name
            );
        }
        let svg = schematic(kind);
        assert!(
            html.contains(&svg),
            "{id}: the documentation lacks the schematic"
        );
        assert!(
            render(kind).contains(kind.def().guid),
            "{id}: modelDescription.xml"
        );
        // the coordinates the instance reads and writes are outputs the page documents
        for &(pos, vel) in defs::coordinates(kind) {
            for vref in [pos, vel] {
                let v = kind
                    .variable(vref)
                    .unwrap_or_else(|| panic!("{id}: coordinate value reference {vref}"));
                assert_eq!(v.causality, Causality::Output, "{id}: {}", v.name);
            }
        }
    }
}

/// No template is left over from a model that was renamed or removed.
#[test]
fn every_model_template_belongs_to_a_model() {
    let dir = root().join("packaging/templates/models");
    let ids: BTreeSet<String> = ModelKind::ALL
        .iter()
        .map(|k| format!("{}.html", k.def().identifier))
        .collect();
    let files: BTreeSet<String> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files, ids, "{}: one template per model", dir.display());
}

/// The committed fuzz seeds cover every model: the FMU states of `tests/fuzz/seeds/deserialize/`
/// (written by `LEADSCREW_WRITE_SEEDS=1 cargo test --release --test robustness fuzz_seeds`) and
/// the call-sequence program `models` of `make_call_sequences.py`, which instantiates each model
/// by its index.
#[test]
fn the_fuzz_seeds_cover_every_model() {
    for &kind in ModelKind::ALL {
        let id = kind.def().identifier;
        let seed = root().join(format!("tests/fuzz/seeds/deserialize/{id}-fresh.bin"));
        assert!(
            seed.is_file(),
            "{} is missing: run LEADSCREW_WRITE_SEEDS=1 cargo test --release --test robustness fuzz_seeds",
            seed.display()
        );
    }
    let file = "tests/fuzz/seeds/make_call_sequences.py";
    let text = read(file);
    let models = between(&text, "'models':", "),", file);
    let range = format!("for k in range({})", ModelKind::ALL.len());
    assert!(
        models.contains(&range),
        "{file}: the seed 'models' must instantiate every model ({range}), then run the script \
         from tests/fuzz"
    );
}

/// The README's table of the FMUs and docs/physics.md §4 (one section per model, headed with
/// its book section) describe every model.
#[test]
fn the_documents_describe_every_model() {
    let readme = read("README.md");
    let table = between(&readme, "| FMU | book section |", "\n\n", "README.md");
    let physics = read("docs/physics.md");
    let chapter = between(&physics, "## 4 ", "\n## 5 ", "docs/physics.md");
    let headings: Vec<&str> = chapter
        .lines()
        .filter(|l| l.starts_with("### 4."))
        .collect();
    for &kind in ModelKind::ALL {
        let def = kind.def();
        assert!(
            table.contains(&format!("| `{}` | {}", def.identifier, def.section)),
            "README.md: the table of the FMUs lacks `{}` (book {})",
            def.identifier,
            def.section
        );
        assert!(
            headings
                .iter()
                .any(|h| h.contains(&format!("({})", def.section))),
            "docs/physics.md §4: no section on {} (a heading `### 4.N ... ({})`)",
            def.identifier,
            def.section
        );
    }
}

/// tests/models_physics.rs runs its checks of energy, limits and balance over its own list of
/// the models beyond the basic one.
#[test]
fn the_physics_tests_list_every_model() {
    let file = "tests/models_physics.rs";
    let text = read(file);
    let list = between(&text, "const ALL_BUT_BASIC: [ModelKind; ", "];", file);
    let listed: Vec<&str> = list
        .split("ModelKind::")
        .skip(1) // the declaration before the first
        .map(|s| s.trim_end_matches(|c: char| !c.is_alphanumeric()))
        .collect();
    let expected: Vec<String> = ModelKind::ALL
        .iter()
        .filter(|&&k| k != ModelKind::Basic)
        .map(|k| format!("{k:?}"))
        .collect();
    assert_eq!(
        listed, expected,
        "{file}: `ALL_BUT_BASIC` must list every model but the basic one, in table order (and \
         `stored` and `fastest_period` there must know its springs)"
    );
    assert!(
        list.starts_with(&format!(
            "const ALL_BUT_BASIC: [ModelKind; {}]",
            expected.len()
        )),
        "{file}: the length of `ALL_BUT_BASIC`"
    );
}
