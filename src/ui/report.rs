//! The design report: one self-contained HTML file (figures embedded as PNG data, no
//! network) with the system, the norm and c̄, the Jacobians, the three conditions with their
//! worst points, the certificate with its boxes, the pair and its decay, the effort against
//! the continuous law, the robustness margins and the exported controller. The figures are
//! the views' figures, rasterised in software, so the report is the same from the CLI, the
//! desktop and the browser.

use std::fmt::Write as _;

use super::{Playground, Tab};
use crate::core::design::codegen::{self, ControllerOptions, Lang};
use crate::core::model::system::Loop;
use crate::core::verify::certify::{self, Certificate};
use crate::core::verify::robust;

/// Budgets of the computations a report runs when the playground has no result yet.
#[derive(Debug, Clone, Copy)]
pub struct ReportBudget {
    /// The certificate's time limit (s), when none is in the playground.
    pub certify_secs: f64,
    /// Boxes per measurement-margin branch-and-bound.
    pub margin_boxes: usize,
}

impl Default for ReportBudget {
    fn default() -> Self {
        Self {
            certify_secs: 5.0,
            margin_boxes: robust::MARGIN_BOXES,
        }
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn vector(v: &[f64]) -> String {
    format!(
        "({})",
        v.iter()
            .map(|x| super::number(*x))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// The report for the playground's system (its analysis and pairs must be current: call
/// after `poll`). Runs the certificate when the playground has none for this system.
pub fn html(pg: &mut Playground, budget: ReportBudget) -> Result<String, String> {
    let sys = pg.model.system.clone().ok_or("no system compiles")?;
    pg.model
        .analysis
        .clone()
        .filter(|a| std::sync::Arc::ptr_eq(&a.system, &sys))
        .ok_or("the analysis of this system is still running")?;
    let checked = pg
        .model
        .conditions
        .clone()
        .filter(|c| std::sync::Arc::ptr_eq(&c.system, &sys))
        .ok_or("the conditions of this system are still being checked")?;
    let sc = &sys.scenario;
    let certificate: Certificate = match &pg.model.design.certificate {
        Some(c) => (**c).clone(),
        None => certify::certify(
            &sys,
            &certify::CertifyOptions {
                time_limit_secs: budget.certify_secs,
                ..Default::default()
            },
        )
        .map_err(|e| format!("certifying: {e}"))?,
    };
    let mut out = String::new();
    let _ = write!(
        out,
        "<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{} — design report</title><style>{}</style></head><body>",
        esc(&sc.name),
        STYLE
    );
    let _ = write!(
        out,
        "<h1>{}</h1><p>{}</p><p class=\"meta\">contraction-lab design report, generated on {}</p>",
        esc(&sc.name),
        esc(&sc.description),
        codegen::today_utc()
    );
    system_section(&mut out, &sys);
    conditions_section(&mut out, &checked.report);
    certificate_section(&mut out, &certificate);
    // The figures: the certificate's boxes over the heatmap, then the views.
    let shared = std::sync::Arc::new(certificate.clone());
    let had = pg
        .model
        .design
        .certificate
        .replace(std::sync::Arc::clone(&shared));
    let size = egui::vec2(900.0, 600.0);
    let figures = [
        (
            Tab::Heatmap,
            "The certificate's boxes over μ(∂f/∂x): green certified, amber undecided, purple failing",
            true,
        ),
        (
            Tab::Heatmap,
            "μ(∂f/∂x) over the plotted plane with S⁺, S⁻, Σ and C_d",
            false,
        ),
        (
            Tab::Phase,
            "The closed-loop phase portrait with the pairs",
            false,
        ),
        (
            Tab::Decay,
            "|x(t) − y(t)| against the bound (and the disturbance tube)",
            false,
        ),
        (Tab::Time, "x(t), u(t) and H(t) of the selected pair", false),
    ];
    let show_boxes = pg.heatmap.show_boxes;
    for (k, (tab, caption, boxes)) in figures.iter().enumerate() {
        if k == 2 {
            pairs_section(&mut out, pg);
        }
        pg.heatmap.show_boxes = *boxes;
        if !*boxes && *tab == Tab::Heatmap {
            pg.model.design.certificate = None;
        }
        let png = pg.figure(*tab, size, 1.0).to_png()?;
        let _ = write!(
            out,
            "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
            esc(caption),
            super::figure::base64(&png),
            esc(caption)
        );
        pg.model.design.certificate = Some(std::sync::Arc::clone(&shared));
    }
    pg.heatmap.show_boxes = show_boxes;
    pg.model.design.certificate = had;
    robustness_section(&mut out, pg, &certificate, budget);
    code_section(&mut out, &sys, &certificate);
    out.push_str("</body></html>\n");
    Ok(out)
}

const STYLE: &str = "body{font-family:sans-serif;max-width:960px;margin:2em auto;padding:0 1em;color:#222}\
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;margin-top:2em}table{border-collapse:collapse}\
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:left;font-family:monospace}\
.pass{color:#0a7a30;font-weight:bold}.fail{color:#b00020;font-weight:bold}.meta{color:#666}\
figure{margin:1.5em 0}img{max-width:100%;border:1px solid #ddd}pre{background:#f6f6f6;padding:1em;overflow:auto}";

fn system_section(out: &mut String, sys: &crate::core::model::system::System) {
    let sc = &sys.scenario;
    out.push_str("<h2>The system</h2><table>");
    let row = |out: &mut String, k: &str, v: String| {
        let _ = write!(out, "<tr><th>{}</th><td>{}</td></tr>", esc(k), esc(&v));
    };
    row(out, "states", sc.states.join(", "));
    row(out, "inputs", sc.inputs.join(", "));
    for (i, f) in sc.f.iter().enumerate() {
        row(out, &format!("f[{}]", sc.states[i]), f.clone());
    }
    if let Some(g) = &sc.g {
        row(
            out,
            "g",
            g.iter()
                .map(|r| format!("[{}]", r.join(", ")))
                .collect::<Vec<_>>()
                .join(" "),
        );
    }
    row(
        out,
        "u⁺",
        sc.u_plus.as_ref().map_or("0".into(), |v| v.join(", ")),
    );
    row(
        out,
        "u⁻",
        sc.u_minus.as_ref().map_or("0".into(), |v| v.join(", ")),
    );
    row(out, "H", sc.switching.clone());
    for (k, v) in &sc.params {
        let text = match v.range {
            Some([lo, hi]) => format!(
                "{} (the plant's: any in [{}, {}])",
                super::number(v.value),
                super::number(lo),
                super::number(hi)
            ),
            None => super::number(v.value),
        };
        row(out, &format!("parameter {k}"), text);
    }
    row(
        out,
        "norm",
        format!(
            "μ{}{}",
            sys.norm.kind.as_str(),
            match (&sc.measure.weights, &sc.measure.metric) {
                (Some(w), _) => format!(
                    ", weighted by W = diag({})",
                    w.iter()
                        .map(|v| super::number(*v))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                (_, Some(_)) => ", with a metric P".into(),
                _ => String::new(),
            }
        ),
    );
    row(out, "c̄", super::number(sys.c_bar()));
    let region: Vec<String> = sc
        .states
        .iter()
        .zip(sc.region_box())
        .map(|(s, [lo, hi])| format!("{s} ∈ [{}, {}]", super::number(lo), super::number(hi)))
        .collect();
    row(out, "C_d", region.join(", "));
    out.push_str("</table>");
    if sys.n_params() > 0 {
        let values: Vec<String> = sys
            .uncertain_params()
            .iter()
            .map(|(k, v, _)| format!("{k} = {}", super::number(*v)))
            .collect();
        let _ = write!(
            out,
            "<p>Uncertain parameters: the controller (u±, H), ∂f/∂x below, the maps and the simulated pairs are at the nominal parameter values {}; the conditions are checked at parameter samples of P and the certificate ranges over P.</p>",
            esc(&values.join(", "))
        );
    }
    out.push_str("<h3>Jacobians</h3>");
    for (title, l) in [
        ("∂f/∂x", Loop::Open),
        ("∂F⁺/∂x", Loop::Plus),
        ("∂F⁻/∂x", Loop::Minus),
    ] {
        let _ = write!(out, "<p>{title}</p><table>");
        for r in sys.jacobian_text(l) {
            out.push_str("<tr>");
            for e in r {
                let _ = write!(out, "<td>{}</td>", esc(&e));
            }
            out.push_str("</tr>");
        }
        out.push_str("</table>");
    }
}

fn conditions_section(out: &mut String, r: &crate::core::analysis::ConditionsReport) {
    let _ = write!(
        out,
        "<h2>The conditions of Theorem 3 on a grid of C_d</h2><p class=\"{}\">{}</p><table><tr><th>condition</th><th>verdict</th><th>worst</th><th>limit</th><th>at</th><th>points</th></tr>",
        if r.holds { "pass" } else { "fail" },
        match (r.holds, r.parameter_samples) {
            (true, 0) => "all three conditions hold on the grid".to_string(),
            (false, 0) => "a condition fails on the grid".to_string(),
            (h, n) => format!(
                "{} on the grid at {n} parameter samples of P (its corners, centre, nominal values and {} per parameter; sampled, not proved){}",
                if h {
                    "all three conditions hold"
                } else {
                    "a condition fails"
                },
                crate::core::analysis::SAMPLES_PER_AXIS,
                r.conditions
                    .iter()
                    .filter(|c| !c.holds)
                    .filter_map(|c| c.worst_params.as_ref())
                    .map(|p| format!(
                        "; condition fails with {}",
                        p.iter()
                            .map(|(k, v)| format!("{k} = {v}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ))
                    .collect::<String>()
            ),
        }
    );
    for c in &r.conditions {
        let _ = write!(
            out,
            "<tr><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            c.id,
            if c.holds { "pass" } else { "fail" },
            if c.holds { "PASS" } else { "FAIL" },
            c.worst.map_or("—".into(), super::number_short),
            super::number(c.limit),
            c.at.as_deref().map_or("—".into(), vector),
            c.points
        );
    }
    out.push_str("</table>");
    if let Some(c) = r.rate {
        let _ = write!(
            out,
            "<p>rate c = min(c₁, c₂) = {}</p>",
            super::number_short(c)
        );
    }
}

fn certificate_section(out: &mut String, c: &Certificate) {
    let class = match c.verdict {
        certify::Verdict::Certified => "pass",
        _ => "fail",
    };
    let _ = write!(
        out,
        "<h2>The interval certificate on all of C_d</h2><p class=\"{class}\">{}</p><p>{} certified, {} undecided, {} counterexample boxes; {} of C_d certified in {:.2} s.</p><ul>",
        esc(&codegen::certificate_note(c)),
        c.certified,
        c.undecided,
        c.counterexample_boxes,
        crate::ui::text::certified_percent(c),
        c.elapsed_secs
    );
    for n in &c.notes {
        let _ = write!(out, "<li>{}</li>", esc(n));
    }
    out.push_str("</ul>");
}

fn pairs_section(out: &mut String, pg: &Playground) {
    out.push_str("<h2>Simulated pairs</h2><table><tr><th>x₀</th><th>y₀</th><th>bound K e^(−ct)|x₀ − y₀|</th><th>fitted rate</th><th>effort ∫|u|² (switched)</th><th>effort (continuous)</th></tr>");
    for p in &pg.model.pairs.list {
        let r = &p.result;
        let (_, b) = &r.closed;
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            vector(&r.starts[0]),
            vector(&r.starts[1]),
            match b.violated_at {
                Some(t) => format!("violated at t = {}", super::number_short(t)),
                None => "holds at every sample".into(),
            },
            b.fitted_rate.map_or("—".into(), super::number_short),
            super::number_short(r.effort_switched),
            super::number_short(r.effort_continuous)
        );
    }
    out.push_str("</table>");
}

fn robustness_section(out: &mut String, pg: &Playground, c: &Certificate, budget: ReportBudget) {
    let Some(sys) = pg.model.system.clone() else {
        return;
    };
    out.push_str("<h2>Robustness margins</h2>");
    match pg.model.pair().and_then(|p| p.disturbed.as_ref()) {
        Some(d) => {
            let _ = write!(out, "<p>{}</p>", esc(&super::views::decay::disturbance_summary(d)));
            if c.verdict != certify::Verdict::Certified {
                out.push_str("<p class=\"fail\">The conditions are not certified, so this tube is not promised.</p>");
            }
        }
        None => out.push_str("<p>No <code>[disturbance]</code> in the scenario: add one (input, bound) for the disturbance tube.</p>"),
    }
    let required = if c.verdict == certify::Verdict::Certified {
        c.rate
    } else {
        0.5 * sys.c_bar()
    };
    match robust::measurement_margin(&sys, required, budget.margin_boxes) {
        Ok(m) => {
            let _ = write!(
                out,
                "<p>Measurement error of H: with |H_measured − H| ≤ η the switch may apply u⁺ where H &gt; −η and u⁻ where H &lt; η. Proved rates (interval branch-and-bound on C_d with {} boxes per η; η relative to max|H| = {}):</p><table><tr><th>η</th><th>proved rate</th></tr>",
                m.max_boxes,
                super::number_short(m.h_scale)
            );
            for (eta, rate) in &m.table {
                let _ = write!(
                    out,
                    "<tr><td>{}</td><td>{}</td></tr>",
                    super::number_short(*eta),
                    super::number_short(*rate)
                );
            }
            let _ = write!(
                out,
                "</table><p>The largest η found that keeps rate {}: <strong>{}</strong>.</p>",
                super::number_short(m.required_rate),
                super::number_short(m.eta_max)
            );
        }
        Err(e) => {
            let _ = write!(out, "<p>No measurement margin: {}</p>", esc(&e.to_string()));
        }
    }
}

fn code_section(out: &mut String, sys: &crate::core::model::system::System, c: &Certificate) {
    out.push_str("<h2>The controller</h2>");
    for lang in Lang::ALL {
        let opts = ControllerOptions {
            notes: codegen::dated_notes(codegen::certificate_note(c)),
            ..ControllerOptions::default()
        };
        match codegen::controller(&sys.scenario, lang, &opts) {
            Ok(code) => {
                let _ = write!(
                    out,
                    "<details{}><summary>{}</summary><pre>{}</pre></details>",
                    if lang == Lang::C { " open" } else { "" },
                    lang.as_str(),
                    esc(&code)
                );
            }
            Err(e) => {
                let _ = write!(out, "<p>{}: {}</p>", lang.as_str(), esc(&e.to_string()));
            }
        }
    }
}
