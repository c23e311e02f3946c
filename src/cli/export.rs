//! `export`: the switched law as a self-contained controller in C, Python or Rust, the
//! certificate's verdict and the date in its header.

use std::path::PathBuf;

use clap::Args;

use crate::core::design::codegen::{self, ControllerOptions};
use crate::core::model::system::System;
use crate::core::verify::certify::{self, CertifyOptions};

use super::args::{LangArg, ScenarioArgs};
use super::output::{NominalParams, out, write_file};
use super::{CliError, Exit};

/// Arguments of `export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Target language.
    #[arg(long, value_enum)]
    lang: LangArg,
    /// Output file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The function's name.
    #[arg(long, default_value = "controller")]
    name: String,
    /// The regularised law with boundary layer |H| < EPS instead of the switch.
    #[arg(long)]
    regularized: Option<f64>,
    /// Time budget of the certificate whose verdict goes into the header (s).
    #[arg(long = "certify-secs", default_value_t = 5.0)]
    certify_secs: f64,
    /// Do not certify (the header says so).
    #[arg(long = "no-certify")]
    no_certify: bool,
}

impl ExportArgs {
    /// Writes the controller to `--out` or standard output.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sc = self.scenario.load()?;
        let sys = self.scenario.compile(&sc)?;
        let opts = ControllerOptions {
            name: self.name.clone(),
            regularized_eps: self.regularized,
            notes: {
                let mut notes = codegen::dated_notes(self.verdict(&sys));
                if let Some(p) = NominalParams::of(&sys) {
                    let values: Vec<String> = p
                        .parameter_values
                        .iter()
                        .map(|(k, v)| format!("{k} = {v}"))
                        .collect();
                    notes.insert(
                        1,
                        format!(
                            "the controller (u±, H) uses the nominal parameter values {}; the certificate line above says what the plant was proved over",
                            values.join(", ")
                        ),
                    );
                }
                notes
            },
        };
        let code = codegen::controller_for(&sys, self.lang.into(), &opts)?;
        match &self.out {
            Some(path) => {
                write_file(path, code.as_bytes())?;
                eprintln!("wrote {}", path.display());
            }
            None => out!("{code}")?,
        }
        Ok(Exit::Success)
    }

    /// The header's line on the certificate.
    fn verdict(&self, sys: &System) -> String {
        if self.no_certify {
            return "certificate: not run (--no-certify)".to_string();
        }
        let opts = CertifyOptions {
            time_limit_secs: self.certify_secs.max(0.01),
            ..Default::default()
        };
        match certify::certify(sys, &opts) {
            Ok(c) => codegen::certificate_note(&c),
            Err(e) => format!("certificate: could not run ({e})"),
        }
    }
}
