//! `measure`: μ, H, the region and the Jacobians at one point.

use clap::Args;

use crate::core::analysis;

use super::args::{Format, NormArg, Overrides, ScenarioArgs, parse_vector};
use super::output::{Nominal, NominalParams, nominal_suffix, outln, print_json};
use super::{CliError, Exit};

/// Arguments of `measure`.
#[derive(Debug, Args)]
pub struct MeasureArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// The point, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    at: String,
    /// Norm override.
    #[arg(long)]
    norm: Option<NormArg>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

impl MeasureArgs {
    /// Prints the point's report.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sys = self.scenario.system(&Overrides::norm(self.norm))?;
        let x = parse_vector(&self.at, sys.n, "--at")?;
        let r = analysis::measure_at(&sys, &x);
        match self.format {
            Format::Text => outln!(
                "point {:?}: μ_{} open loop {:.6}, F⁺ {:.6}, F⁻ {:.6}; H = {:.6} ({:?}){}",
                r.point,
                r.norm,
                r.mu_open_loop,
                r.mu_plus,
                r.mu_minus,
                r.h,
                r.region,
                nominal_suffix(&sys)
            )?,
            _ => print_json(&Nominal {
                result: &r,
                nominal: NominalParams::of(&sys),
            })?,
        }
        Ok(Exit::Success)
    }
}
