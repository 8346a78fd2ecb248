//! `documentation/index.html` of each FMU, rendered from the templates in `packaging/templates/`:
//!
//! - `index.html`: the page every model shares (the generic form of docs/physics.md §3, the
//!   friction law §2, the events §6, the variable table, the capabilities), with one block per
//!   part that is a model's own;
//! - `models/<identifier>.html`: those parts for one model (docs/physics.md §4.1–§4.7, and its
//!   misprints, §10), a child template of `index.html`;
//! - `events.html`: one macro per row of the event table (§6.2) that the model templates call.
//!
//! The template engine is minijinja: it has no proc-macros and no dependencies with the features
//! used here, its `extends`/`block` fit one page with per-model parts, and with
//! [`UndefinedBehavior::Strict`] a misspelt or missing variable is an error instead of an empty
//! string. A block of `index.html` that a model template must fill calls `required()`, which fails
//! the rendering with the block's name, so a forgotten part is an error, not a blank.
//!
//! The templates are compiled into the binary (`include_str!`), and the model's template is chosen
//! by the exhaustive `match` of [`model_template`]: a new `ModelKind` does not compile until it
//! has a template file, and `tests::every_model_template_renders` renders every one of them.
//!
//! Escaping: every value that comes from the variable table is written through [`escape`] (the
//! same escaping as `modelDescription.xml`); the text of the templates and the schematic (static
//! SVG drawn in `schematic.rs`) are trusted markup and written as they are.

use super::{
    cycle_svg, escape, model_variables, presentation, schematic, selectors, start_text,
    CO_SIMULATION_FLAGS, DEFAULT_EXPERIMENT, GENERATION_TOOL,
};
use leadscrew_models::defs;
use leadscrew_models::table::{Causality, Initial, Start, VarDef, LOG_CATEGORIES, SELECTORS};
use leadscrew_models::values::Values;
use leadscrew_models::ModelKind;
use minijinja::syntax::SyntaxConfig;
use minijinja::value::Value;
use minijinja::{context, AutoEscape, Environment, Error, ErrorKind, UndefinedBehavior};
use std::sync::OnceLock;

/// The page (`templates/index.html`).
const INDEX: (&str, &str) = ("index.html", include_str!("../../templates/index.html"));

/// The rows of the event table (`templates/events.html`).
const EVENTS: (&str, &str) = ("events.html", include_str!("../../templates/events.html"));

/// `(name, source)` of the model template `models/<identifier>.html`.
macro_rules! model_template {
    ($identifier:literal) => {
        (
            concat!("models/", $identifier, ".html"),
            include_str!(concat!("../../templates/models/", $identifier, ".html")),
        )
    };
}

/// The documentation template of `kind`: `(name, source)`, the name being
/// `models/<identifier>.html` (a test checks that it matches the table's identifier).
pub fn model_template(kind: ModelKind) -> (&'static str, &'static str) {
    match kind {
        ModelKind::Basic => model_template!("LeadScrewBasic"),
        ModelKind::Antibacklash => model_template!("LeadScrewAntibacklash"),
        ModelKind::ThreadCompliance => model_template!("LeadScrewThreadCompliance"),
        ModelKind::Backlash => model_template!("LeadScrewBacklash"),
        ModelKind::SupportCompliance => model_template!("LeadScrewSupportCompliance"),
        ModelKind::ThreadSupportCompliance => model_template!("LeadScrewThreadSupportCompliance"),
        ModelKind::NutCompliance => model_template!("LeadScrewNutCompliance"),
    }
}

/// The template environment: the syntax as written in the templates (a line that holds only a
/// block tag leaves no line behind; the final newline of a file is kept), strict undefined
/// variables, and [`escape`] for every value that is not marked safe.
fn environment() -> Result<Environment<'static>, Error> {
    let mut env = Environment::new();
    env.set_syntax(
        SyntaxConfig::builder()
            .trim_blocks(true)
            .lstrip_blocks(true)
            .keep_trailing_newline(true)
            .build()?,
    );
    env.set_undefined_behavior(UndefinedBehavior::Strict);
    env.set_auto_escape_callback(|_| AutoEscape::Custom("xml".into()));
    env.set_formatter(|out, _state, value| {
        match value.as_str() {
            Some(s) if value.is_safe() => out.write_str(s)?,
            Some(s) => out.write_str(&escape(s))?,
            None => out.write_str(&escape(&value.to_string()))?,
        }
        Ok(())
    });
    env.add_function("required", |block: &str| -> Result<Value, Error> {
        Err(Error::new(
            ErrorKind::InvalidOperation,
            format!("the model template does not fill the block {block} of index.html"),
        ))
    });
    for (name, source) in [INDEX, EVENTS] {
        env.add_template(name, source)?;
    }
    for &kind in ModelKind::ALL {
        let (name, source) = model_template(kind);
        env.add_template(name, source)?;
    }
    Ok(env)
}

/// The environment, set up once (the templates are parsed when it is).
fn shared_environment() -> Result<&'static Environment<'static>, String> {
    static ENV: OnceLock<Result<Environment<'static>, String>> = OnceLock::new();
    ENV.get_or_init(|| environment().map_err(|e| format!("documentation templates: {e}")))
        .as_ref()
        .map_err(Clone::clone)
}

/// The start value in the variable table of the page: the value, a selector's with its item
/// name, or a dash.
fn start_cell(v: &VarDef) -> String {
    match v.start {
        None => "—".to_string(),
        Some(Start::Integer(i)) if v.selector.is_some() => {
            let item = v
                .selector
                .and_then(|d| SELECTORS.iter().find(|e| e.name == d))
                .and_then(|e| e.items.iter().find(|it| i64::from(it.value) == i));
            match item {
                Some(it) => format!("{i} ({})", it.name),
                None => i.to_string(),
            }
        }
        Some(s) => start_text(s),
    }
}

/// The calculated parameters of `kind` at the table's defaults (docs/physics.md §11.1, §11.3),
/// as (name, value) in the text of the page; an error if the defaults do not validate.
fn calculated_at_defaults(kind: ModelKind) -> Result<Vec<(&'static str, String)>, String> {
    let c = defs::calculated(&Values::start(kind))
        .map_err(|e| format!("the defaults of {}: {e}", kind.def().identifier))?;
    let num = |x: f64| format!("{x:.6}");
    Ok(vec![
        ("lead_angle", num(c.lead_angle)),
        ("efficiency_forward", num(c.efficiency_forward)),
        ("efficiency_backward", num(c.efficiency_backward)),
        ("self_locking", c.self_locking.to_string()),
    ])
}

/// The variables of the template `index.html` for `kind`; the values are plain text (escaped on
/// output), except `schematic`.
fn page_context(kind: ModelKind) -> Result<Value, String> {
    let def = kind.def();
    let calculated = calculated_at_defaults(kind)?;
    let variables: Vec<Value> = model_variables(kind)
        .into_iter()
        .map(|v| {
            // a calculated parameter has no start value: the page gives its value at the defaults
            let start = match calculated.iter().find(|(name, _)| *name == v.name) {
                Some((_, value)) if v.causality == Causality::CalculatedParameter => {
                    format!("{value} (at the defaults)")
                }
                _ => start_cell(v),
            };
            let ty = match v.selector {
                Some(d) => format!("{} ({d})", v.ty.name()),
                None => v.ty.name().to_string(),
            };
            let bound = |b: Option<Start>| b.map(start_text).unwrap_or_default();
            let display = v
                .unit
                .and_then(presentation)
                .and_then(|p| p.display)
                .map(|d| d.0)
                .unwrap_or("");
            context! {
                name => v.name,
                vr => v.vr,
                type => ty,
                causality => v.causality.name(),
                variability => v.variability.name(),
                initial => v.initial.map(Initial::name).unwrap_or(""),
                start,
                unit => v.unit.unwrap_or(""),
                display_unit => display,
                min => bound(v.min),
                max => bound(v.max),
                description => v.description,
            }
        })
        .collect();
    let selectors: Vec<Value> = selectors(kind)
        .into_iter()
        .map(|e| {
            let items: Vec<Value> = e
                .items
                .iter()
                .map(|it| context! { value => it.value, name => it.name, description => it.description })
                .collect();
            context! { name => e.name, description => e.description, items }
        })
        .collect();
    let pairs = |list: &[(&'static str, &'static str)]| -> Vec<Value> {
        list.iter()
            .map(|&(name, value)| context! { name, value })
            .collect()
    };
    let log_categories: Vec<Value> = LOG_CATEGORIES
        .iter()
        .map(|&(name, description)| context! { name, description })
        .collect();
    let calculated: Vec<Value> = calculated
        .into_iter()
        .map(|(name, value)| context! { name, value })
        .collect();
    Ok(context! {
        identifier => def.identifier,
        title => def.title,
        section => def.section,
        guid => def.guid,
        generation_tool => GENERATION_TOOL,
        schematic => Value::from_safe_string(schematic(kind)),
        cycle => Value::from_safe_string(cycle_svg(kind)),
        variables,
        selectors,
        co_simulation => pairs(CO_SIMULATION_FLAGS),
        default_experiment => pairs(DEFAULT_EXPERIMENT),
        log_categories,
        calculated,
    })
}

/// `documentation/index.html` of the model: a self-contained page (inline CSS, no scripts, no
/// external resources) with the physics, the book's equation numbers, the corrected misprints,
/// and the interface generated from the variable table. Fails with the template's error (a
/// template that does not parse, an undefined variable, a required block left out).
pub fn render_documentation(kind: ModelKind) -> Result<String, String> {
    let env = shared_environment()?;
    let (name, _) = model_template(kind);
    let ctx = page_context(kind)?;
    env.get_template(name)
        .and_then(|t| t.render(ctx))
        .map_err(|e| format!("{name}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_template_is_named_after_its_model() {
        for &kind in ModelKind::ALL {
            let (name, source) = model_template(kind);
            assert_eq!(
                name,
                format!("models/{}.html", kind.def().identifier),
                "{kind:?}"
            );
            assert!(
                source.starts_with("{% extends \"index.html\" %}"),
                "{name} must extend index.html"
            );
        }
    }

    #[test]
    fn every_model_template_renders() {
        for &kind in ModelKind::ALL {
            let html = render_documentation(kind).unwrap_or_else(|e| panic!("{kind:?}: {e}"));
            assert!(html.starts_with("<!DOCTYPE html>\n"), "{kind:?}");
            assert!(html.ends_with("</html>\n"), "{kind:?}");
            assert!(html.contains(kind.def().guid), "{kind:?}");
            for block in ["overview", "book", "groups"] {
                assert!(!html.contains(&format!("{{% block {block}")), "{kind:?}");
            }
        }
    }

    /// Every page documents the lead, the thread form, the efficiencies and the end stops
    /// (docs/physics.md §11) and gives the calculated parameters at the defaults: 2 mm per turn
    /// on r_m = 5 mm, μ' = 0.2 − 0.08 on the square thread, μ̃1 = 0.2 > tan λ.
    #[test]
    fn every_page_shows_the_lead_thread_form_efficiency_and_stops() {
        let tl = 0.002 / (2.0 * std::f64::consts::PI * 0.005);
        let mu = 0.2 - 0.08;
        let eta_f = tl * (1.0 - mu * tl) / (tl + mu);
        let eta_b = (tl - mu) / (tl * (1.0 + mu * tl));
        for &kind in ModelKind::ALL {
            let html = render_documentation(kind).unwrap_or_else(|e| panic!("{kind:?}: {e}"));
            for name in [
                "lead",
                "flank_angle",
                "N_flank",
                "end_stops",
                "x_min",
                "x_max",
                "k_stop",
                "c_stop",
                "F_stop",
            ] {
                assert!(
                    html.contains(&format!("<code>{name}</code>")),
                    "{kind:?}: {name}"
                );
            }
            for (name, value) in [
                ("lead_angle", format!("{:.6}", tl.atan())),
                ("efficiency_forward", format!("{eta_f:.6}")),
                ("efficiency_backward", format!("{eta_b:.6}")),
                ("self_locking", "true".to_string()),
            ] {
                let row =
                    format!("<tr><td><code>{name}</code></td><td class=\"num\">{value}</td></tr>");
                assert!(html.contains(&row), "{kind:?}: no row {row}");
            }
            assert!(
                html.contains("an end stop would pull"),
                "{kind:?}: stop events"
            );
        }
    }

    /// A model template that leaves out a required block, or names a variable the page does not
    /// have, fails to render (with the block's or the variable's place), instead of rendering a
    /// page with a blank.
    #[test]
    fn a_missing_block_or_variable_is_an_error() {
        let mut env = environment().expect("environment");
        let (_, basic) = model_template(ModelKind::Basic);
        let start = basic.find("{% block book %}").expect("book block");
        let endblock = "{% endblock %}";
        let end = start + basic[start..].find(endblock).expect("end") + endblock.len();
        let without_book = format!("{}{}", &basic[..start], &basic[end..]);
        env.add_template_owned("models/NoBook.html", without_book)
            .expect("parses");
        let e = env
            .get_template("models/NoBook.html")
            .and_then(|t| t.render(page_context(ModelKind::Basic).expect("defaults")))
            .expect_err("a missing block must fail");
        assert!(e.to_string().contains("block book"), "{e}");

        let with_typo = basic.replace("{% block q %}", "{% block q %}{{ identifer }}");
        env.add_template_owned("models/Typo.html", with_typo)
            .expect("parses");
        let e = env
            .get_template("models/Typo.html")
            .and_then(|t| t.render(page_context(ModelKind::Basic).expect("defaults")))
            .expect_err("an undefined variable must fail");
        assert_eq!(e.kind(), ErrorKind::UndefinedError, "{e}");
    }

    #[test]
    fn table_values_are_escaped_and_markup_is_not() {
        let env = environment().expect("environment");
        let out = env
            .render_str(
                "{{ a }}|{{ b }}|{{ n }}",
                context! { a => "<i>&'\"", b => Value::from_safe_string("<i>x</i>".into()), n => 7 },
            )
            .expect("renders");
        assert_eq!(out, "&lt;i&gt;&amp;&apos;&quot;|<i>x</i>|7");
    }
}
