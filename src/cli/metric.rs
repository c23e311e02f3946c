//! `metric`: a metric P (any n ≥ 2) for the 2-norm |x|_P with the scenario's u±, maximising the
//! rate; `--write` puts P into `[measure] metric`.

use crate::core::model::measure::NormKind;
use clap::Args;

use crate::core::design::metric::{MetricError, search_metric};

use super::args::{Format, ScenarioArgs};
use super::output::{outln, print_json};
use super::{CliError, Exit};

/// Arguments of `metric`.
#[derive(Debug, Args)]
pub struct MetricArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Points per axis.
    #[arg(long, default_value_t = 41)]
    grid: usize,
    /// Write the metric into the scenario file.
    #[arg(long)]
    write: bool,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

impl MetricArgs {
    /// Searches P; exit 1 when none works or the check with it fails.
    pub fn run(&self) -> Result<Exit, CliError> {
        let mut sc = self.scenario.load()?;
        let r = search_metric(&sc, self.grid).map_err(|e| match e {
            MetricError::Infeasible(_) | MetricError::NotDefinite => CliError::NoMetric(e),
            _ => CliError::Metric(e),
        })?;
        match self.format {
            Format::Text => outln!(
                "P = {:?}: rate {:.6} on the samples (κ = {:.3}, {:?} S+/S-/Σ points, {} round(s)); check with this metric: {}",
                r.p,
                r.rate,
                r.condition,
                r.points,
                r.rounds,
                if r.check.holds {
                    "all three conditions hold"
                } else {
                    "FAILS"
                }
            )?,
            _ => print_json(&r)?,
        }
        if self.write {
            sc.measure.norm = NormKind::Two;
            sc.measure.weights = None;
            sc.measure.metric = Some(r.p.iter().map(|row| row.to_vec()).collect());
            self.scenario.write_back(&sc)?;
        }
        Ok(Exit::holds(r.check.holds))
    }
}
