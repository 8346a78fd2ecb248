//! The picture of one stick-slip cycle in each model's documentation: the model itself (its
//! [`Instance`], in process) runs the DefaultExperiment's scenario, the start values (2 rad/s
//! against a 50 N resisting load), and the last complete cycle of the coupling torque is drawn
//! as inline SVG with the stick phases shaded and the static breakaway torque as a line.
//!
//! The breakaway line is the torque at which the stuck drive starts to slip forward, from the
//! rigid drive's statics (docs/physics.md §9, check 1 at rest: (5.11), (5.18)):
//! τ_b = r_m ξ (R − F0) + T0 with ξ at μ_s = −μ̃1 (the resisting load presses the − flank), and
//! for the antibacklash nut (docs/physics.md §4.2) the main half's ξ1 at μ_s = +μ̃1 plus the
//! preload's r_m (ξ1 + ξ2) P. The rigid models break away on the line. In the compliant models
//! the same static balance holds for a slowly loaded drive, but the compliance oscillates under
//! the stick-slip and its inertial forces make the threads break away below the line.

use super::escape;
use leadscrew_fmu::instance::Instance;
use leadscrew_models::table::Start;
use leadscrew_models::{vr, ModelKind};
use std::fmt::Write as _;

/// Communication step and length of the run (the DefaultExperiment's).
const STEP: f64 = 1e-5;
const STEPS: usize = 5000;

/// The start value of the model's variable `vref`.
fn start(kind: ModelKind, vref: u32) -> f64 {
    match kind.variable(vref).and_then(|v| v.start) {
        Some(Start::Real(x)) => x,
        _ => 0.0,
    }
}

/// The static forward breakaway torque of the model at its start values, N m.
pub fn breakaway_torque(kind: ModelKind) -> f64 {
    let s = |v| start(kind, v);
    let (r_m, tl, mu1) = (s(vr::R_M), s(vr::LEAD_ANGLE).tan(), s(vr::MU_COULOMB));
    let xi = |mu: f64| (mu - tl) / (1.0 + mu * tl);
    let load = s(vr::F_LOAD) - s(vr::F0);
    match kind {
        ModelKind::Antibacklash => {
            let xi2 = (mu1 + tl) / (1.0 - mu1 * tl);
            let p = s(vr::K_N) * s(vr::DELTA_N);
            r_m * xi(mu1) * load + s(vr::T0) + r_m * (xi(mu1) + xi2) * p
        }
        _ => r_m * xi(-mu1) * load + s(vr::T0),
    }
}

/// (t, τ, stuck) at every communication point of the run, or the error that stopped it.
fn run(kind: ModelKind) -> Result<Vec<(f64, f64, bool)>, String> {
    let mut inst = Instance::new(kind);
    inst.setup_experiment(None, 0.0, None)
        .and_then(|_| inst.enter_initialization())
        .and_then(|()| inst.exit_initialization())
        .map_err(|e| e.message().to_string())?;
    let sample = |inst: &Instance| -> Result<(f64, f64, bool), String> {
        let tau = inst
            .get_real(vr::TAU_COUPLING)
            .map_err(|e| e.message().to_string())?;
        let mode = inst
            .get_integer(vr::MODE)
            .map_err(|e| e.message().to_string())?;
        Ok((inst.time(), tau, mode == 0))
    };
    let mut out = vec![sample(&inst)?];
    for k in 0..STEPS {
        inst.do_step(k as f64 * STEP, STEP)
            .map_err(|e| e.message().to_string())?;
        out.push(sample(&inst)?);
    }
    Ok(out)
}

/// The SVG of the last complete stick-slip cycle (from the start of one stick phase to the start
/// of the next), with a caption; a sentence instead if the run shows no complete cycle.
pub fn cycle_svg(kind: ModelKind) -> String {
    let samples = match run(kind) {
        Ok(s) => s,
        Err(e) => return format!("<p>(no picture: the run failed: {})</p>", escape(&e)),
    };
    let starts: Vec<usize> = (1..samples.len())
        .filter(|&i| samples[i].2 && !samples[i - 1].2)
        .collect();
    let [.., a, b] = starts[..] else {
        return "<p>(no picture: the run shows no complete stick-slip cycle)</p>".to_string();
    };
    let window = &samples[a.saturating_sub(1)..=b];
    let tau_b = breakaway_torque(kind);
    let (w, h, left, bottom, top, right) = (640.0, 260.0, 64.0, 36.0, 12.0, 24.0);
    let (t0, t1) = (window[0].0, window[window.len() - 1].0);
    let lo = window.iter().map(|s| s.1).fold(tau_b, f64::min);
    let hi = window.iter().map(|s| s.1).fold(tau_b, f64::max);
    let pad = 0.08 * (hi - lo).max(1e-12);
    let (lo, hi) = (lo - pad, hi + pad);
    let x = |t: f64| left + (t - t0) / (t1 - t0) * (w - left - right);
    let y = |v: f64| top + (hi - v) / (hi - lo) * (h - top - bottom);
    let mut svg = String::new();
    let _ = write!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {w} {h}\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">"
    );
    // stick phases
    let mut i = 0;
    while i < window.len() {
        if window[i].2 {
            let j = (i..window.len())
                .find(|&j| !window[j].2)
                .unwrap_or(window.len() - 1);
            let _ = write!(
                svg,
                "<rect x=\"{:.1}\" y=\"{top}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#dde8f5\"/>",
                x(window[i].0),
                x(window[j].0) - x(window[i].0),
                h - top - bottom
            );
            i = j + 1;
        } else {
            i += 1;
        }
    }
    // axes and ticks
    let _ = write!(
        svg,
        "<rect x=\"{left}\" y=\"{top}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"#444\"/>",
        w - left - right,
        h - top - bottom
    );
    for k in 0..=4 {
        let v = lo + (hi - lo) * f64::from(k) / 4.0;
        let _ = write!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{v:.4}</text>",
            left - 4.0,
            y(v) + 4.0
        );
        let t = t0 + (t1 - t0) * f64::from(k) / 4.0;
        let _ = write!(
            svg,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{:.2}</text>",
            x(t),
            h - bottom + 14.0,
            t * 1e3
        );
    }
    let _ = write!(
        svg,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">time (ms)</text>",
        left + (w - left - right) / 2.0,
        h - 4.0
    );
    let _ = write!(
        svg,
        "<text transform=\"translate(12 {:.1}) rotate(-90)\" text-anchor=\"middle\">tau_coupling (N.m)</text>",
        top + (h - top - bottom) / 2.0
    );
    // breakaway line and the torque
    let _ = write!(
        svg,
        "<line x1=\"{left}\" x2=\"{:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#c0392b\" stroke-dasharray=\"5 3\"/>",
        w - right,
        y(tau_b),
        y(tau_b)
    );
    let _ = write!(
        svg,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\" fill=\"#c0392b\">static breakaway torque</text>",
        w - right - 4.0,
        y(tau_b) - 4.0
    );
    let points: Vec<String> = window
        .iter()
        .map(|s| format!("{:.2},{:.2}", x(s.0), y(s.1)))
        .collect();
    let _ = write!(
        svg,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f4e79\" stroke-width=\"1.5\"/>",
        points.join(" ")
    );
    svg.push_str("</svg>");
    format!(
        "<figure>{svg}<figcaption>One stick-slip cycle of the default experiment (the start values: \
         <code>omega_in</code> = 2 rad/s against <code>F_load</code> = −50 N), \
         {:.3} ms to {:.3} ms: the coupling torque <code>tau_coupling</code> (blue), the stick \
         phases (<code>mode</code> = 0) shaded, and the static breakaway torque \
         τ<sub>b</sub> = {tau_b:.4} N·m (red, dashed). While stuck, the motor winds the coupling \
         up at k·omega_in until the threads break away; the screw then slips, overtakes the motor \
         and stops again. A model with rigid threads breaks away on the line; compliant threads \
         and supports oscillate, and their inertial forces make the threads break away \
         earlier.</figcaption></figure>",
        t0 * 1e3,
        t1 * 1e3
    )
}
