//! `robust`: the disturbance tube of `[disturbance]` on the scenario's first pair, and the
//! rate proved under measurement errors of H.

use std::sync::Arc;

use clap::Args;

use crate::core::model::system::System;
use crate::core::verify::certify::{self, CertifyOptions, Verdict};
use crate::core::verify::robust::measurement_margin;

use super::args::{ScenarioArgs, require};
use super::output::{RobustJson, TubeJson, print_json};
use super::{CliError, Exit};

/// Arguments of `robust`.
#[derive(Debug, Args)]
pub struct RobustArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Rate to keep under measurement error (default: c̄/2).
    #[arg(long)]
    rate: Option<f64>,
    /// Boxes per branch-and-bound.
    #[arg(long = "max-boxes", default_value_t = crate::core::verify::robust::MARGIN_BOXES)]
    max_boxes: usize,
}

impl RobustArgs {
    /// Prints the margins; exit 1 when the disturbed pair leaves its tube.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sc = self.scenario.load()?;
        let sys = Arc::new(self.scenario.compile(&sc)?);
        let required = self.rate.unwrap_or(0.5 * sys.c_bar());
        require(
            required.is_finite() && required > 0.0 && self.max_boxes > 0,
            "--rate must be positive and --max-boxes at least 1",
        )?;
        let margin = measurement_margin(&sys, required, self.max_boxes)?;
        let disturbed = sc
            .pairs
            .first()
            .and_then(|p| crate::ui::simulate_pair(&sys, [&p.x0, &p.y0], p.t_end, false).disturbed);
        // The tube is a promise only where the conditions are proved.
        let promised = disturbed.is_some() && certified(&sys);
        print_json(&RobustJson {
            scenario: &sc.name,
            disturbance: disturbed.as_ref().map(|d| TubeJson::new(d, promised)),
            measurement_margin: &margin,
            parameters: (sys.n_params() > 0).then(|| {
                let ranges: Vec<(String, [f64; 2])> = sys
                    .uncertain_params()
                    .iter()
                    .map(|(k, _, r)| (k.clone(), *r))
                    .collect();
                format!(
                    "the proved margin rates and the gain G hold {} (boxes over C_d × P); the disturbed pair is simulated with the nominal values",
                    crate::core::verify::certify::parameter_qualifier(&ranges)
                )
            }),
        })?;
        let outside = disturbed.is_some_and(|d| d.outside_at.is_some());
        Ok(Exit::holds(!outside))
    }
}

/// Whether the certificate proves the conditions within 5 s.
fn certified(sys: &System) -> bool {
    let opts = CertifyOptions {
        time_limit_secs: 5.0,
        ..Default::default()
    };
    certify::certify(sys, &opts).is_ok_and(|c| c.verdict == Verdict::Certified)
}
