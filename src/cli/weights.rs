//! `weights`: diagonal weights W for μ1/μ∞ that enlarge the open loop's contraction region
//! in C_d; `--write` puts them into the scenario.

use clap::Args;

use crate::core::design::weights::search_weights;

use super::args::{Format, NormArg, Overrides, ScenarioArgs, require};
use super::output::{Nominal, NominalParams, Sampled, nominal_suffix, outln, print_json};
use super::{CliError, Exit};

/// Arguments of `weights`.
#[derive(Debug, Args)]
pub struct WeightsArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Norm override (1 or inf).
    #[arg(long)]
    norm: Option<NormArg>,
    /// Points per axis.
    #[arg(long, default_value_t = 101)]
    grid: usize,
    /// Write `[measure] weights` into the scenario file.
    #[arg(long)]
    write: bool,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

impl WeightsArgs {
    /// Searches the weights and prints the area gained.
    pub fn run(&self) -> Result<Exit, CliError> {
        let mut sc = self.scenario.load_with(&Overrides::norm(self.norm))?;
        let sys = self.scenario.compile(&sc)?;
        require(
            (2..=2001).contains(&self.grid),
            "--grid must be in 2..=2001",
        )?;
        let r = search_weights(&sys, self.grid)?;
        match self.format {
            Format::Text => outln!(
                "weights {:?}: contracting fraction of C_d {:.4} -> {:.4}, area gained {:.6} (sampled on {} points, not proved; {} evaluations){}",
                r.weights,
                r.fraction_before,
                r.fraction_after,
                r.area_gained,
                r.points,
                r.evaluations,
                nominal_suffix(&sys)
            )?,
            _ => print_json(&Nominal {
                result: &Sampled {
                    result: &r,
                    evidence: "the fractions and the area are sampled on the grid's points, not proved",
                },
                nominal: NominalParams::of(&sys),
            })?,
        }
        if self.write {
            sc.measure.weights = Some(r.weights.clone());
            sc.measure.metric = None;
            self.scenario.write_back(&sc)?;
        }
        Ok(Exit::Success)
    }
}
