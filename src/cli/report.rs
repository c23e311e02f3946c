//! `report`: the design report, one self-contained HTML file with the figures embedded.

use std::path::PathBuf;

use clap::Args;

use crate::ui::report::ReportBudget;
use crate::ui::{Playground, Synchronous};

use super::args::{ScenarioArgs, require};
use super::output::{Nominal, NominalParams, ReportSummary, create_dir, print_json, write_file};
use super::{CliError, Exit};

/// Arguments of `report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder (report.html goes there).
    #[arg(long)]
    out: PathBuf,
    /// Time budget of the certificate (s).
    #[arg(long = "certify-secs", default_value_t = 5.0)]
    certify_secs: f64,
}

impl ReportArgs {
    /// Writes `report.html` into `--out` and prints what it holds.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sc = self.scenario.load()?;
        let sys = self.scenario.compile(&sc)?;
        require(
            self.certify_secs.is_finite() && self.certify_secs > 0.0,
            "--certify-secs must be a positive number of seconds",
        )?;
        let mut pg = Playground::with_scenario(&sc);
        pg.poll(&Synchronous);
        let budget = ReportBudget {
            certify_secs: self.certify_secs,
            ..Default::default()
        };
        let html = crate::ui::report::html(&mut pg, budget).map_err(CliError::Report)?;
        create_dir(&self.out)?;
        let file = self.out.join("report.html");
        write_file(&file, html.as_bytes())?;
        print_json(&Nominal {
            result: &ReportSummary {
                report: file.display().to_string(),
                bytes: html.len(),
                figures: html.matches("<img ").count(),
            },
            nominal: NominalParams::of(&sys),
        })?;
        Ok(Exit::Success)
    }
}
