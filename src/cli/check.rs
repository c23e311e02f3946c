//! `check`: the three conditions of Theorem 3 on a grid of C_d.

use clap::Args;

use crate::core::analysis::{self, ConditionsReport};
use crate::core::model::system::System;

use super::args::{Format, Overrides, ScenarioArgs, require};
use super::output::{Sampled, outln, print_json};
use super::{CliError, Exit};

/// Arguments of `check`.
#[derive(Debug, Args)]
#[command(mut_arg("norm", |a| a.help("Norm override (keeps the scenario's weights)")))]
pub struct CheckArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    overrides: Overrides,
    /// Grid points per axis.
    #[arg(long, default_value_t = 201)]
    grid: usize,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

impl CheckArgs {
    /// Checks the conditions; exit 0 when they hold, 1 when one fails.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sys = self.scenario.system(&self.overrides)?;
        require(
            (2..=4001).contains(&self.grid),
            &format!("--grid must be between 2 and 4001, got {}", self.grid),
        )?;
        let report = analysis::check_conditions(&sys, self.grid);
        let evidence = if sys.n_params() == 0 {
            "sampled on the grid's points, not proved: `certify` proves the conditions on C_d"
                .to_string()
        } else {
            format!(
                "sampled over (x, p): the grid's points of C_d at each of {} parameter samples of P ({}), not proved: `certify` proves the conditions on C_d × P",
                report.parameter_samples,
                samples_rule()
            )
        };
        match self.format {
            Format::Json | Format::Csv => print_json(&Sampled {
                result: &report,
                evidence: &evidence,
            })?,
            Format::Text => print_text(&sys, &report)?,
        }
        Ok(Exit::holds(report.holds))
    }
}

/// Labels of the three conditions and of their worst value.
const CONDITIONS: [(&str, &str); 3] = [
    ("μ(∂F⁺/∂x) ≤ −c̄ on S̄⁺", "worst μ"),
    ("μ(∂F⁻/∂x) ≤ −c̄ on S̄⁻", "worst μ"),
    ("μ(g(u⁺−u⁻)∇Hᵀ) = 0 on Σ", "largest |μ|"),
];

fn print_text(sys: &System, r: &ConditionsReport) -> Result<(), CliError> {
    outln!(
        "{} — μ_{} with c̄ = {}, grid {} per axis, {} Σ points",
        sys.scenario.name,
        r.norm,
        r.c_bar,
        r.grid,
        r.sigma_points
    )?;
    if sys.n_params() > 0 {
        outln!(
            "  over C_d × P, P = {}: {} parameter samples ({})",
            param_box(sys),
            r.parameter_samples,
            samples_rule()
        )?;
    }
    for (c, (name, label)) in r.conditions.iter().zip(CONDITIONS) {
        // The shortest decimal that round-trips: 4.4e-8 is not "0.000000".
        let worst = c.worst.map_or("—".to_string(), |w| format!("{w:?}"));
        let at = c.at.as_ref().map_or(String::new(), |a| {
            format!(
                " at {}{}",
                exact_point(a),
                with_params(c.worst_params.as_ref())
            )
        });
        let undef = if c.undefined > 0 {
            format!(
                ", {}{}",
                crate::ui::undefined_points(c.undefined, c.undefined_at.as_deref()),
                with_params(c.undefined_params.as_ref())
            )
        } else {
            String::new()
        };
        outln!(
            "  [{}] condition {}: {name}: {label} {worst}{at} over {} points{undef}",
            if c.holds { "ok" } else { "FAIL" },
            c.id,
            c.points
        )?;
    }
    if r.singular_sigma_points > 0 {
        outln!(
            "  [FAIL] 0 is not a regular value of H: ∇H vanishes at {} Σ point(s), first at {} — the theorem does not apply there",
            r.singular_sigma_points,
            crate::ui::point(r.singular_at.as_deref().unwrap_or_default())
        )?;
    }
    for d in &r.discontinuities {
        outln!("  [FAIL] {d}")?;
    }
    match r.rate {
        Some(c) => outln!("  rate c = min(c1, c2) = {c:?} on the grid")?,
        None => outln!("  rate: no points checked")?,
    }
    let verdict = match (r.holds, sys.n_params()) {
        (true, 0) => {
            "all conditions hold at the grid's points (sampled, not proved: `certify` proves them on C_d)"
        }
        (true, _) => {
            "all conditions hold at the grid's points and parameter samples (sampled over (x, p), not proved: `certify` proves them on C_d × P)"
        }
        (false, 0) => "some condition fails",
        (false, _) => "some condition fails (at the parameter values named beside its worst point)",
    };
    outln!("  {verdict}")?;
    Ok(())
}

/// How the parameter samples are chosen.
fn samples_rule() -> String {
    format!(
        "P's corners, its centre, the nominal values and {} evenly spaced values of each parameter with the others nominal",
        analysis::SAMPLES_PER_AXIS
    )
}

/// P as `b ∈ [4.5, 6], k ∈ [1, 2]`.
fn param_box(sys: &System) -> String {
    let parts: Vec<String> = sys
        .uncertain_params()
        .iter()
        .map(|(k, _, r)| format!("{k} ∈ [{}, {}]", r[0], r[1]))
        .collect();
    parts.join(", ")
}

/// ` with b = 6, k = 1` (empty without parameters).
fn with_params(p: Option<&std::collections::BTreeMap<String, f64>>) -> String {
    match p {
        Some(p) if !p.is_empty() => {
            let parts: Vec<String> = p.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            format!(" with {}", parts.join(", "))
        }
        _ => String::new(),
    }
}

/// A point as (x1, x2, …) with each coordinate the shortest decimal that reads back to it
/// (exact, unlike the playground's short numbers), never a Rust debug string.
fn exact_point(x: &[f64]) -> String {
    let parts: Vec<String> = x.iter().map(|v| v.to_string()).collect();
    format!("({})", parts.join(", "))
}
