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
        match self.format {
            Format::Json | Format::Csv => print_json(&Sampled {
                result: &report,
                evidence: "sampled on the grid's points, not proved: `certify` proves the conditions on C_d",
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
    for (c, (name, label)) in r.conditions.iter().zip(CONDITIONS) {
        // The shortest decimal that round-trips: 4.4e-8 is not "0.000000".
        let worst = c.worst.map_or("—".to_string(), |w| format!("{w:?}"));
        let at =
            c.at.as_ref()
                .map_or(String::new(), |a| format!(" at {}", exact_point(a)));
        let undef = if c.undefined > 0 {
            format!(
                ", {}",
                crate::ui::undefined_points(c.undefined, c.undefined_at.as_deref())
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
    outln!(
        "  {}",
        if r.holds {
            "all conditions hold at the grid's points (sampled, not proved: `certify` proves them on C_d)"
        } else {
            "some condition fails"
        }
    )?;
    Ok(())
}

/// A point as (x1, x2, …) with each coordinate the shortest decimal that reads back to it
/// (exact, unlike the playground's short numbers), never a Rust debug string.
fn exact_point(x: &[f64]) -> String {
    let parts: Vec<String> = x.iter().map(|v| v.to_string()).collect();
    format!("({})", parts.join(", "))
}
