//! `certify`: the three conditions proved on all of C_d by interval branch-and-bound (or
//! the largest certified box around a point), and the box's forward invariance.

use std::sync::Arc;

use clap::Args;

use crate::core::model::system::System;
use crate::core::verify::certify::{self, Certificate, CertifyOptions, Verdict};
use crate::core::verify::invariance::{self, Invariance, LargestBox};

use super::args::{Format, Overrides, ScenarioArgs, parse_vector, require};
use super::output::{CertifyJson, outln, print_json};
use super::{CliError, Exit};

/// Arguments of `certify`.
#[derive(Debug, Args)]
pub struct CertifyArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Certify the rate c̄ − δ (and condition 3 to δ).
    #[arg(long, default_value_t = 1e-6)]
    delta: f64,
    /// Maximum bisection depth.
    #[arg(long, default_value_t = 48)]
    depth: u32,
    /// Time budget in seconds.
    #[arg(long = "time-limit", default_value_t = 10.0)]
    time_limit: f64,
    #[command(flatten)]
    overrides: Overrides,
    /// Include every leaf box in the JSON.
    #[arg(long = "with-boxes")]
    with_boxes: bool,
    /// Keep going after a counterexample (maps every failing region within the budget).
    #[arg(long)]
    exhaustive: bool,
    /// Instead of C_d, find the largest certified box centred here (comma-separated),
    /// scaled from C_d's half sides, and check that it is forward invariant.
    #[arg(long, allow_hyphen_values = true)]
    around: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

impl CertifyArgs {
    /// Certifies; exit 0 certified, 1 counterexample (or no box), 3 undecided.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sys = self.scenario.system(&self.overrides)?;
        require(
            self.time_limit.is_finite() && self.time_limit > 0.0,
            "--time-limit must be a positive number of seconds",
        )?;
        let opts = CertifyOptions {
            delta: self.delta,
            max_depth: self.depth,
            time_limit_secs: self.time_limit,
            stop_at_counterexample: !self.exhaustive,
            ..Default::default()
        };
        match &self.around {
            Some(p) => self.around(sys, p, opts),
            None => self.whole_box(&sys, &opts),
        }
    }

    /// The certificate on C_d and C_d's forward invariance.
    fn whole_box(&self, sys: &System, opts: &CertifyOptions) -> Result<Exit, CliError> {
        let cert = certify::certify(sys, opts).map_err(|source| CliError::Certify {
            path: self.scenario.scenario.clone(),
            source,
        })?;
        let region = sys.scenario.region_box();
        let inv = invariance::check_invariance(
            sys,
            &region,
            self.depth.min(30),
            self.time_limit.min(5.0),
        )
        .map_err(CliError::Invariance)?;
        match self.format {
            Format::Text => {
                print_certificate_text(sys, &cert)?;
                print_invariance_text(&inv)?;
            }
            _ => print_json(&CertifyJson::new(
                sys,
                &cert,
                self.delta,
                self.with_boxes,
                &inv,
            ))?,
        }
        Ok(match cert.verdict {
            Verdict::Certified => Exit::Success,
            Verdict::Counterexample => Exit::Fails,
            Verdict::Undecided => Exit::Incomplete,
        })
    }

    /// The largest certified box around `centre` and its forward invariance.
    fn around(&self, sys: System, centre: &str, opts: CertifyOptions) -> Result<Exit, CliError> {
        let p = parse_vector(centre, sys.n, "--around")?;
        let found =
            invariance::largest_box(Arc::new(sys), &p, 4.0, opts).map_err(CliError::GrowBox)?;
        match self.format {
            Format::Text => print_box_text(&p, &found)?,
            _ => print_json(&found)?,
        }
        Ok(Exit::holds(!found.region.is_empty()))
    }
}

fn print_box_text(p: &[f64], found: &LargestBox) -> Result<(), CliError> {
    if found.region.is_empty() {
        outln!("no box around {p:?} could be certified")?;
    } else {
        outln!(
            "largest certified box found around {p:?} (bisection on the scale): {:?} (scale {:.4} of C_d's half sides, {} tries, {:.2} s)",
            found.region,
            found.scale,
            found.tries,
            found.elapsed_secs
        )?;
    }
    if let Some(inv) = &found.invariance {
        print_invariance_text(inv)?;
    }
    Ok(())
}

fn print_invariance_text(inv: &Invariance) -> Result<(), CliError> {
    match (&inv.verdict, &inv.outward) {
        (Verdict::Certified, _) => outln!(
            "forward invariant: the field points inward on every face (tangent only where F± are proved Lipschitz)"
        )?,
        (_, Some(o)) => outln!(
            "NOT forward invariant: on the {} face of {} at {:?}{} the field points out (F = [{:.4}, {:.4}]); the contraction bound holds only while both trajectories stay in C_d",
            o.side,
            o.state,
            o.x,
            if o.params.is_empty() {
                String::new()
            } else {
                format!(" with the parameters {:?}", o.params)
            },
            o.f_i[0],
            o.f_i[1]
        )?,
        _ => {
            outln!("forward invariance undecided")?;
            for note in inv.notes.iter().skip(1) {
                outln!("  {note}")?;
            }
        }
    }
    if !inv.parameter_ranges.is_empty() && inv.verdict == Verdict::Certified {
        outln!(
            "(the plant's: {})",
            certify::parameter_qualifier(&inv.parameter_ranges)
        )?;
    }
    if !inv.fixed_states.is_empty() {
        outln!("(on the slice: {} held fixed)", inv.fixed_states.join(", "))?;
    }
    Ok(())
}

fn print_certificate_text(sys: &System, c: &Certificate) -> Result<(), CliError> {
    let region: Vec<String> = sys
        .scenario
        .region_box()
        .iter()
        .zip(&sys.scenario.states)
        .map(|(r, s)| format!("{s} ∈ [{}, {}]", r[0], r[1]))
        .collect();
    let over = c.parameter_qualifier();
    outln!(
        "conditions 1–3 of Theorem 3: {} on {}{} at rate {} (c̄ = {}, μ{})",
        c.verdict.as_str(),
        region.join(" × "),
        if over.is_empty() {
            String::new()
        } else {
            format!(" {over}")
        },
        c.rate,
        sys.c_bar(),
        sys.norm.kind.as_str()
    )?;
    if let Some(x) = &c.counterexample {
        let with: Vec<String> = c
            .parameter_ranges
            .iter()
            .zip(&x.params)
            .map(|((k, _), v)| format!("{k} = {v:?}"))
            .collect();
        outln!(
            "counterexample: condition {} fails at {:?}{}: μ ≥ {:.6} > {:.6}",
            x.condition,
            x.x,
            if with.is_empty() {
                String::new()
            } else {
                format!(" with {}", with.join(", "))
            },
            x.mu_lower,
            x.limit
        )?;
    }
    outln!(
        "boxes: {} certified, {} undecided, {} with a counterexample; {} evaluated, depth {}, {:.3} s{}",
        c.certified,
        c.undecided,
        c.counterexample_boxes,
        c.evaluated,
        c.max_depth_reached,
        c.elapsed_secs,
        if c.budget_exhausted {
            " (budget spent)"
        } else {
            ""
        }
    )?;
    for n in &c.notes {
        outln!("note: {n}")?;
    }
    Ok(())
}
