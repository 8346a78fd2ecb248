//! A hand-drawn schematic of each model, as inline SVG for `documentation/index.html`.
//!
//! One drawing of the drive (motor, coupling k, screw on its supports c, T0, nut of mass m on its
//! bearing c_x, F0, load R) that every model shares, plus what the model adds: the preloaded
//! second nut half (5.4), the thread contact spring k_c, c_c (5.5, 5.7) and its backlash δ_b
//! (5.5.1), the axial support springs k1, c1 of the screw mass m1 (5.6, 5.7), the rotational
//! mounting k2, c2 of the nut inertia I2 (5.8). The parts are chosen by an exhaustive `match`,
//! so a new model cannot be drawn without deciding which it has. Static, trusted markup; no
//! scripts, no external resources.

use leadscrew_models::ModelKind;
use std::fmt::Write as _;

/// What a model adds to the common drawing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Parts {
    antibacklash: bool,
    thread_spring: bool,
    backlash: bool,
    axial_supports: bool,
    nut_rotation: bool,
}

fn parts(kind: ModelKind) -> Parts {
    let none = Parts::default();
    match kind {
        ModelKind::Basic => none,
        ModelKind::Antibacklash => Parts {
            antibacklash: true,
            ..none
        },
        ModelKind::ThreadCompliance => Parts {
            thread_spring: true,
            ..none
        },
        ModelKind::Backlash => Parts {
            thread_spring: true,
            backlash: true,
            ..none
        },
        ModelKind::SupportCompliance => Parts {
            axial_supports: true,
            ..none
        },
        ModelKind::ThreadSupportCompliance => Parts {
            thread_spring: true,
            axial_supports: true,
            ..none
        },
        ModelKind::NutCompliance => Parts {
            nut_rotation: true,
            ..none
        },
    }
}

/// `base` with the subscript `s`.
fn sub(base: &str, s: &str) -> String {
    format!("{base}<tspan baseline-shift=\"sub\" font-size=\"75%\">{s}</tspan>")
}

/// A zig-zag spring from (x0, y) to (x1, y) (horizontal) with `n` teeth of height `a`.
fn spring_h(x0: f64, x1: f64, y: f64, n: usize, a: f64) -> String {
    let mut d = format!("M{x0:.1},{y:.1}");
    let lead = (x1 - x0) * 0.15;
    let _ = write!(d, " L{:.1},{y:.1}", x0 + lead);
    let w = (x1 - x0 - 2.0 * lead) / n as f64;
    for i in 0..n {
        let xa = x0 + lead + w * (i as f64 + 0.25);
        let xb = x0 + lead + w * (i as f64 + 0.75);
        let _ = write!(d, " L{xa:.1},{:.1} L{xb:.1},{:.1}", y - a, y + a);
    }
    let _ = write!(d, " L{:.1},{y:.1} L{x1:.1},{y:.1}", x1 - lead);
    format!("<path d=\"{d}\" class=\"sp\"/>")
}

/// The same, vertical, from (x, y0) to (x, y1).
fn spring_v(x: f64, y0: f64, y1: f64, n: usize, a: f64) -> String {
    let mut d = format!("M{x:.1},{y0:.1}");
    let lead = (y1 - y0) * 0.15;
    let _ = write!(d, " L{x:.1},{:.1}", y0 + lead);
    let w = (y1 - y0 - 2.0 * lead) / n as f64;
    for i in 0..n {
        let ya = y0 + lead + w * (i as f64 + 0.25);
        let yb = y0 + lead + w * (i as f64 + 0.75);
        let _ = write!(d, " L{:.1},{ya:.1} L{:.1},{yb:.1}", x - a, x + a);
    }
    let _ = write!(d, " L{x:.1},{:.1} L{x:.1},{y1:.1}", y1 - lead);
    format!("<path d=\"{d}\" class=\"sp\"/>")
}

/// A dashpot from (x0, y) to (x1, y).
fn dashpot_h(x0: f64, x1: f64, y: f64) -> String {
    let xm = 0.5 * (x0 + x1);
    format!(
        "<path d=\"M{x0:.1},{y:.1} L{:.1},{y:.1} M{:.1},{:.1} L{:.1},{:.1} L{:.1},{:.1} L{:.1},{:.1} \
         M{:.1},{:.1} L{:.1},{:.1} M{:.1},{y:.1} L{x1:.1},{y:.1}\" class=\"sp\"/>",
        xm - 4.0,
        xm - 10.0,
        y - 7.0,
        xm + 6.0,
        y - 7.0,
        xm + 6.0,
        y + 7.0,
        xm - 10.0,
        y + 7.0,
        xm - 4.0,
        y - 5.0,
        xm - 4.0,
        y + 5.0,
        xm + 2.0
    )
}

/// Ground hatching under the segment (x0..x1, y).
fn ground(x0: f64, x1: f64, y: f64) -> String {
    let mut d = format!("M{x0:.1},{y:.1} L{x1:.1},{y:.1}");
    let mut x = x0 + 4.0;
    while x <= x1 {
        let _ = write!(d, " M{x:.1},{y:.1} L{:.1},{:.1}", x - 6.0, y + 6.0);
        x += 8.0;
    }
    format!("<path d=\"{d}\" class=\"gr\"/>")
}

fn text(x: f64, y: f64, anchor: &str, body: &str) -> String {
    format!("<text x=\"{x:.1}\" y=\"{y:.1}\" text-anchor=\"{anchor}\">{body}</text>")
}

/// The thread kinematics of the model, in words for the caption line.
fn kinematics(kind: ModelKind) -> String {
    let rt = format!("{} tan λ", sub("r", "m"));
    match kind {
        ModelKind::Basic | ModelKind::Antibacklash => format!("rigid threads: x = {rt} · θ"),
        ModelKind::SupportCompliance => format!("rigid threads: x − {} = {rt} · θ", sub("x", "1")),
        ModelKind::NutCompliance => format!("rigid threads: x = {rt} · (θ − {})", sub("θ", "2")),
        ModelKind::ThreadCompliance | ModelKind::Backlash => {
            format!("thread deflection δ = x cos λ − {} θ sin λ", sub("r", "m"))
        }
        ModelKind::ThreadSupportCompliance => format!(
            "thread deflection δ = (x − {}) cos λ − {} θ sin λ",
            sub("x", "1"),
            sub("r", "m")
        ),
    }
}

/// The inline SVG schematic of `kind`.
pub fn schematic(kind: ModelKind) -> String {
    let p = parts(kind);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 660 250\" width=\"660\" \
         height=\"250\" role=\"img\" aria-labelledby=\"schematic-title\" \
         font-family=\"DejaVu Sans, Helvetica, Arial, sans-serif\" font-size=\"13\">\
         <title id=\"schematic-title\">Schematic of the model {}</title>\
         <style>.ln{{stroke:#1d1d1f;stroke-width:1.5;fill:none}} .sp{{stroke:#1d1d1f;\
         stroke-width:1.4;fill:none}} .gr{{stroke:#555;stroke-width:1;fill:none}} \
         .screw{{fill:#dfe6ee;stroke:#1d1d1f;stroke-width:1.4}} .nut{{fill:#f2d9a6;\
         stroke:#1d1d1f;stroke-width:1.4}} .half{{fill:#f7e9c8;stroke:#1d1d1f;stroke-width:1.4}} \
         .blk{{fill:#ececef;stroke:#1d1d1f;stroke-width:1.2}} .ar{{stroke:#b3261e;\
         stroke-width:2;fill:none}} .art{{fill:#b3261e}} text{{fill:#1d1d1f}} \
         .dim{{stroke:#555;stroke-width:1;fill:none;stroke-dasharray:3 2}}</style>",
        kind.def().identifier
    );
    s.push_str(
        "<defs><marker id=\"arr\" viewBox=\"0 0 10 10\" refX=\"9\" refY=\"5\" markerWidth=\"7\" \
         markerHeight=\"7\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\" \
         fill=\"#b3261e\"/></marker><marker id=\"arb\" viewBox=\"0 0 10 10\" refX=\"9\" \
         refY=\"5\" markerWidth=\"6\" markerHeight=\"6\" orient=\"auto-start-reverse\">\
         <path d=\"M0,0 L10,5 L0,10 z\" fill=\"#1d1d1f\"/></marker></defs>",
    );

    // Shaft axis y = 100. Motor and the prescribed input angle.
    s.push_str("<rect x=\"12\" y=\"72\" width=\"62\" height=\"56\" rx=\"6\" class=\"blk\"/>");
    s.push_str(&text(43.0, 96.0, "middle", "motor"));
    s.push_str(&text(43.0, 114.0, "middle", &sub("θ", "i")));
    // Coupling: torsional spring k between motor and screw.
    s.push_str(&spring_h(74.0, 132.0, 100.0, 4, 8.0));
    s.push_str(&text(103.0, 84.0, "middle", "k"));
    s.push_str(&text(103.0, 126.0, "middle", "τ"));

    // Screw with threads, between the supports.
    s.push_str("<rect x=\"132\" y=\"91\" width=\"446\" height=\"18\" class=\"screw\"/>");
    let mut hatch = String::from("<path d=\"");
    let mut x = 186.0;
    while x < 570.0 {
        let _ = write!(hatch, "M{x:.1},91 L{:.1},109 ", x + 6.0);
        x += 9.0;
    }
    hatch.push_str("\" class=\"gr\"/>");
    s.push_str(&hatch);
    s.push_str(&text(262.0, 84.0, "start", "I, θ"));
    // rotation arrow of the screw
    s.push_str("<path d=\"M242,116 A12,6 0 1 0 242,84\" class=\"ln\" marker-end=\"url(#arb)\"/>");

    // Supports (journal bearings) with c, T0; axially fixed or on springs k1, c1.
    for &xs in &[180.0, 548.0] {
        let _ = write!(
            s,
            "<rect x=\"{:.1}\" y=\"109\" width=\"26\" height=\"14\" class=\"blk\"/>\
             <rect x=\"{:.1}\" y=\"77\" width=\"26\" height=\"14\" class=\"blk\"/>",
            xs - 13.0,
            xs - 13.0
        );
        if !p.axial_supports {
            let _ = write!(
                s,
                "<path d=\"M{xs:.1},123 L{xs:.1},146\" class=\"ln\"/>{}",
                ground(xs - 16.0, xs + 16.0, 146.0)
            );
        }
    }
    s.push_str(&text(
        180.0,
        70.0,
        "middle",
        &format!("c, {}", sub("T", "0")),
    ));
    if p.axial_supports {
        // the supports hang from a carriage of mass m1, held axially by k1, c1 to the frame
        s.push_str("<rect x=\"160\" y=\"48\" width=\"410\" height=\"12\" class=\"blk\"/>");
        s.push_str("<path d=\"M180,60 L180,77 M548,60 L548,77\" class=\"ln\"/>");
        s.push_str(&text(
            250.0,
            42.0,
            "middle",
            &format!("{}, {}", sub("m", "1"), sub("x", "1")),
        ));
        s.push_str(&spring_h(570.0, 620.0, 51.0, 3, 4.0));
        s.push_str(&dashpot_h(570.0, 620.0, 70.0));
        s.push_str("<path d=\"M570,51 L570,70 M620,40 L620,80\" class=\"ln\"/>");
        s.push_str(&ground(620.0, 640.0, 80.0));
        s.push_str(&text(
            605.0,
            32.0,
            "middle",
            &format!("{}, {}", sub("k", "1"), sub("c", "1")),
        ));
    }

    // Nut of mass m on its bearing (c_x, F0), with the load R.
    let (nx, nw) = (318.0, 78.0);
    // with backlash the upper half stands off the screw by the (exaggerated) clearance
    let upper_h = if p.backlash { 17.0 } else { 22.0 };
    let _ = write!(
        s,
        "<rect x=\"{nx:.1}\" y=\"68\" width=\"{nw:.1}\" height=\"{upper_h:.1}\" class=\"nut\"/>\
         <rect x=\"{nx:.1}\" y=\"110\" width=\"{nw:.1}\" height=\"22\" class=\"nut\"/>"
    );
    s.push_str(&text(nx + nw / 2.0, 82.0, "middle", "m, x"));
    if p.thread_spring {
        // the thread contact: spring and damper between screw and nut flanks
        let xc = nx + 14.0;
        s.push_str(&spring_v(xc, 109.0, 124.0, 2, 4.0));
        s.push_str(&text(
            nx + nw + 6.0,
            150.0,
            "start",
            &format!("{}, {}", sub("k", "c"), sub("c", "c")),
        ));
        let _ = write!(
            s,
            "<path d=\"M{:.1},146 L{xc:.1},124\" class=\"dim\"/>",
            nx + nw + 4.0
        );
        if p.backlash {
            let xg = nx + nw - 12.0;
            s.push_str(&text(
                xg + 20.0,
                58.0,
                "start",
                &format!("clearance: backlash {}", sub("δ", "b")),
            ));
            let _ = write!(
                s,
                "<path d=\"M{:.1},60 L{xg:.1},88\" class=\"dim\"/>",
                xg + 18.0
            );
        }
    }
    if p.antibacklash {
        // the second, massless half pressed against the opposite flank by the preload spring
        let hx = nx + nw + 34.0;
        let _ = write!(
            s,
            "<rect x=\"{hx:.1}\" y=\"68\" width=\"34\" height=\"22\" class=\"half\"/>\
             <rect x=\"{hx:.1}\" y=\"110\" width=\"34\" height=\"22\" class=\"half\"/>"
        );
        s.push_str(&spring_h(nx + nw, hx, 74.0, 3, 4.0));
        s.push_str(&spring_h(nx + nw, hx, 126.0, 3, 4.0));
        s.push_str(&text(
            nx + nw + 17.0,
            58.0,
            "middle",
            &format!("{}, {}", sub("k", "n"), sub("δ", "n")),
        ));
        s.push_str(&text(
            hx + 17.0,
            150.0,
            "middle",
            &format!("{}, {}", sub("N", "2"), "P"),
        ));
        s.push_str(&text(
            nx + nw / 2.0,
            150.0,
            "middle",
            sub("N", "1").as_str(),
        ));
    }
    if p.nut_rotation {
        // the nut turns by θ2 in its mounting (k2, c2) and has the inertia I2
        let xm = nx + nw / 2.0;
        s.push_str(&spring_v(xm - 12.0, 32.0, 68.0, 3, 5.0));
        let _ = write!(
            s,
            "<path d=\"M{:.1},32 L{:.1},46 M{:.1},56 L{:.1},68 M{:.1},46 L{:.1},46 L{:.1},58 \
             L{:.1},58 L{:.1},46 M{:.1},52 L{:.1},52\" class=\"sp\"/>",
            xm + 12.0,
            xm + 12.0,
            xm + 12.0,
            xm + 12.0,
            xm + 6.0,
            xm + 18.0,
            xm + 18.0,
            xm + 6.0,
            xm + 6.0,
            xm + 8.0,
            xm + 16.0
        );
        let _ = write!(
            s,
            "<path d=\"M{:.1},32 L{:.1},32\" class=\"ln\"/>{}",
            xm - 24.0,
            xm + 24.0,
            ground(xm - 24.0, xm + 24.0, 32.0)
        );
        s.push_str(&text(
            xm + 30.0,
            48.0,
            "start",
            &format!(
                "{}, {} · {}, {}",
                sub("k", "2"),
                sub("c", "2"),
                sub("I", "2"),
                sub("θ", "2")
            ),
        ));
    }
    // The nut bearing: rollers on a rail, with c_x and F0.
    let _ = write!(
        s,
        "<path d=\"M{:.1},132 L{:.1},170\" class=\"ln\"/>\
         <rect x=\"{:.1}\" y=\"170\" width=\"{:.1}\" height=\"14\" class=\"nut\"/>\
         <circle cx=\"{:.1}\" cy=\"189\" r=\"5\" class=\"ln\"/>\
         <circle cx=\"{:.1}\" cy=\"189\" r=\"5\" class=\"ln\"/>{}",
        nx + nw / 2.0,
        nx + nw / 2.0,
        nx + 10.0,
        nw - 20.0,
        nx + 20.0,
        nx + nw - 20.0,
        ground(240.0, 500.0, 194.0)
    );
    s.push_str(&text(
        nx - 8.0,
        182.0,
        "end",
        &format!("{}, {}", sub("c", "x"), sub("F", "0")),
    ));
    // Load R on the nut (drawn resisting: towards −x), and the +x direction.
    let _ = write!(
        s,
        "<path d=\"M{:.1},177 L{:.1},177\" class=\"ar\" marker-end=\"url(#arr)\"/>",
        nx + nw + 60.0,
        nx + nw + 14.0
    );
    s.push_str(&text(
        nx + nw + 64.0,
        181.0,
        "start",
        "R = F_load (&lt; 0: resisting)",
    ));
    s.push_str(
        "<path d=\"M40,230 L100,230\" class=\"ln\" marker-end=\"url(#arb)\"/>\
         <text x=\"106\" y=\"234\">+x</text>",
    );
    s.push_str(&text(650.0, 240.0, "end", &kinematics(kind)));
    s.push_str("</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_has_a_schematic_with_its_parts() {
        for &k in ModelKind::ALL {
            let svg = schematic(k);
            assert!(svg.starts_with("<svg ") && svg.ends_with("</svg>"), "{k:?}");
            assert!(!svg.contains("<script") && !svg.contains("href"), "{k:?}");
            assert_eq!(svg.matches("<svg").count(), 1);
            let p = parts(k);
            assert_eq!(svg.contains(">n</tspan>"), p.antibacklash, "{k:?}");
            assert_eq!(svg.contains(">c</tspan>, c"), p.thread_spring, "{k:?}");
            assert_eq!(svg.contains(">b</tspan>"), p.backlash, "{k:?}");
            assert_eq!(svg.contains(">1</tspan>, c"), p.axial_supports, "{k:?}");
            assert_eq!(svg.contains(">2</tspan>, c"), p.nut_rotation, "{k:?}");
        }
    }
}
