//! `synthesize`: u⁺ = Σ θ_k φ_k by linear or cone programming, checked on a finer grid and
//! certified; `--write` puts the law into the scenario.

use clap::Args;

use crate::core::design::synthesis::{self, Synthesis, SynthesisError};

use super::args::{ObjectiveArg, Overrides, ScenarioArgs, SynthFormat, require};
use super::output::{SynthesisJson, UPlusToml, out, outln, print_json};
use super::{CliError, Exit};

/// Arguments of `synthesize`.
#[derive(Debug, Args)]
#[command(mut_arg("norm", |a| a.help("Norm override (1, 2 or inf)")))]
pub struct SynthesizeArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// `monomials:D` or comma-separated functions of the states, e.g. `x2, x2^2`.
    #[arg(long, default_value = "monomials:2")]
    basis: String,
    /// Effort to minimise.
    #[arg(long, value_enum, default_value_t = ObjectiveArg::MaxAbs)]
    objective: ObjectiveArg,
    /// Points per axis of the first LP grid (refined where the check grid fails).
    #[arg(long, default_value_t = 21)]
    grid: usize,
    /// Points per axis of the check grid.
    #[arg(long = "verify-grid", default_value_t = 201)]
    verify_grid: usize,
    #[command(flatten)]
    overrides: Overrides,
    /// Design for μ(∂F⁺/∂x) ≤ −c̄ − margin on the LP's points (≥ 0).
    #[arg(long, default_value_t = 0.0)]
    margin: f64,
    /// Skip the interval certificate.
    #[arg(long = "no-certify")]
    no_certify: bool,
    /// Write the law into the scenario file's u_plus.
    #[arg(long)]
    write: bool,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SynthFormat::Text)]
    format: SynthFormat,
}

impl SynthesizeArgs {
    /// Designs the law; exit 0 when it holds, 1 when none was found or it does not hold.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sc = self.scenario.load_with(&self.overrides)?;
        let opts = self.options()?;
        let path = self.scenario.scenario.clone();
        let result = synthesis::synthesize(&sc, &opts).map_err(|e| match e {
            SynthesisError::Infeasible { .. } => CliError::NoLaw {
                path,
                source: Box::new(e),
            },
            _ => CliError::Synthesis {
                path,
                source: Box::new(e),
            },
        })?;
        match self.format {
            SynthFormat::Json => print_json(&SynthesisJson::from(&result))?,
            SynthFormat::Toml => {
                let line = toml::to_string(&UPlusToml {
                    u_plus: &result.u_plus,
                })
                .unwrap_or_default();
                out!("{line}")?;
            }
            SynthFormat::Text => print_text(&result)?,
        }
        if self.write {
            self.scenario
                .write_back(&synthesis::with_u_plus(&sc, &result.u_plus))?;
            eprintln!(
                "wrote u_plus = {:?} to {}",
                result.u_plus,
                self.scenario.scenario.display()
            );
        }
        Ok(Exit::holds(result.holds))
    }

    /// The synthesis options, validated.
    fn options(&self) -> Result<synthesis::SynthesisOptions, CliError> {
        let basis = self
            .basis
            .parse::<synthesis::Basis>()
            .map_err(|e| CliError::Arg(format!("--basis: {e}")))?;
        require(
            (2..=2001).contains(&self.grid) && (2..=4001).contains(&self.verify_grid),
            "--grid must be in 2..=2001 and --verify-grid in 2..=4001",
        )?;
        Ok(synthesis::SynthesisOptions {
            basis,
            objective: match self.objective {
                ObjectiveArg::MaxAbs => synthesis::Objective::MaxAbs,
                ObjectiveArg::SumAbs => synthesis::Objective::SumAbs,
            },
            grid: self.grid,
            verify_grid: self.verify_grid,
            margin: self.margin,
            certify: (!self.no_certify).then(synthesis::refinement_certificate),
            ..Default::default()
        })
    }
}

fn print_text(s: &Synthesis) -> Result<(), CliError> {
    for (j, u) in s.u_plus.iter().enumerate() {
        outln!("u_plus[{}] = {u}", j + 1)?;
    }
    let effort = match &s.peak {
        Some(p) => p.describe(),
        None => format!("{:e}", s.effort),
    };
    outln!(
        "effort ({}): {effort}; {} constraint points ({} on Σ), {} round(s)",
        s.objective.as_str(),
        s.constraint_points,
        s.sigma_points,
        s.rounds
    )?;
    outln!(
        "check on a grid of {} points per axis (sampled{}): {}",
        s.check.grid,
        if s.check.parameter_samples > 0 {
            format!(
                " over (x, p): the grid at {} parameter samples of P, its corners, centre and nominal values among them",
                s.check.parameter_samples
            )
        } else {
            String::new()
        },
        if s.check.holds {
            "all three conditions hold"
        } else {
            "FAILS"
        }
    )?;
    if let Some(c) = &s.certificate {
        outln!(
            "certificate at rate {}: {} ({} certified, {} undecided boxes, {:.3} s)",
            c.rate,
            c.verdict.as_str(),
            c.certified,
            c.undecided,
            c.elapsed_secs
        )?;
    }
    outln!(
        "{}",
        if s.holds && s.certificate.is_none() {
            "the law holds on the check grid (no certificate was asked for)"
        } else if s.holds {
            "the law holds (the check grid and the certificate agree)"
        } else {
            "the law is NOT reported as holding (see the check and the certificate)"
        }
    )?;
    for w in &s.warnings {
        outln!("warning: {w}")?;
    }
    Ok(())
}
