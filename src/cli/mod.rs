//! The command-line front end. This folder holds:
//!
//! - this file: [`Cli`], the [`Command`] list and its dispatcher, the exit codes ([`Exit`]),
//!   the one error type ([`CliError`], with [`FileError`]), printed once with its chain of
//!   causes, and the entry point ([`main_with_args`], [`finish`]);
//! - [`args`]: the argument groups several subcommands share (the scenario, the norm and c̄
//!   overrides, a pair's start), the value enums and the parsers of vectors and grids;
//! - [`output`]: standard output (a closed pipe ends the run quietly) and every JSON document
//!   the CLI prints, each a `Serialize` struct;
//! - one file per subcommand (`check.rs`, `measure.rs`, …): its arguments as `XArgs` and
//!   `XArgs::run`.

pub mod args;
pub mod output;

pub mod certify;
pub mod check;
pub mod export;
pub mod figures;
pub mod jacobian;
pub mod map;
pub mod measure;
pub mod metric;
pub mod render;
pub mod report;
pub mod robust;
pub mod simulate;
pub mod sweep;
pub mod synthesize;
pub mod weights;

use std::error::Error as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::core::design::weights::WeightError;
use crate::core::design::{codegen::CodegenError, metric::MetricError, synthesis::SynthesisError};
use crate::core::model::scenario::ScenarioError;
use crate::core::verify::{certify::CertifyError, robust::RobustError};
use crate::render::RenderError;

pub use args::{
    Format, LangArg, LoopArg, ModeArg, NormArg, ObjectiveArg, Overrides, PairArgs, ScenarioArgs,
    SynthFormat, load_scenario, parse_vector,
};
pub use output::OutputError;

/// contraction-lab: see where a system contracts, and design a switching controller that makes it
/// contract everywhere (di Bernardo & Fiore).
#[derive(Debug, Parser)]
#[command(name = "contraction-lab", version, about)]
pub struct Cli {
    /// What to do (no subcommand: open the playground window).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check the three conditions of Theorem 3 over C_d.
    Check(check::CheckArgs),
    /// μ, H, region and Jacobians at one point.
    Measure(measure::MeasureArgs),
    /// A μ map over the region box as little-endian f64 values.
    Map(map::MapArgs),
    /// Print the symbolic Jacobians.
    Jacobian(jacobian::JacobianArgs),
    /// Simulate trajectories (Filippov or regularised).
    Simulate(simulate::SimulateArgs),
    /// Render the views to PNG headless (wgpu offscreen).
    Render(render::RenderArgs),
    /// Design u⁺ = Σ θ_k φ_k by linear (μ1/μ∞), cone (μ2, metrics, n = 2) or LMI (n ≥ 3)
    /// programming, check it on a finer grid and certify it; exit 0 when the law holds on the
    /// grid and is certified, 1 when no law was found or it is not certified.
    Synthesize(synthesize::SynthesizeArgs),
    /// Write the switched law u(x) as a self-contained controller in C, Python or Rust
    /// (the certificate's verdict and the date in its header).
    Export(export::ExportArgs),
    /// Write the design report: one self-contained HTML file (figures embedded) with the
    /// system, the conditions, the certificate, the pairs, the margins and the controller.
    Report(report::ReportArgs),
    /// Robustness margins: the disturbance tube of `[disturbance]` checked on the disturbed
    /// pair, and the rate proved under measurement errors of H. Exit 0 inside the tube (or
    /// no disturbance), 1 outside.
    Robust(robust::RobustArgs),
    /// Prove the three conditions on all of C_d by interval branch-and-bound; exit 0
    /// certified, 1 counterexample, 3 undecided.
    Certify(certify::CertifyArgs),
    /// Search diagonal weights W for μ1/μ∞ that enlarge the open loop's contraction region
    /// in C_d; prints the area gained (`--write` puts the weights into the scenario).
    Weights(weights::WeightsArgs),
    /// Search a metric P (any n ≥ 2) for the 2-norm |x|_P with the scenario's u±, maximising
    /// the rate on samples (cones for n = 2, LMIs beyond), then certify the conditions with
    /// it: exit 0 certified, 1 none found or refuted, 3 undecided; `--write` puts P into
    /// `[measure] metric`.
    Metric(metric::MetricArgs),
    /// Render every scenario in a folder (default assets/scenarios) into figures/.
    Figures(figures::FiguresArgs),
    /// The parameter plane: N×N cells of two parameters (or one and c_bar), each proved,
    /// refuted or undecided over C_d × the cell, with its proved rate; `--shard K/N` and
    /// `--merge PARTS…` split and join it.
    Sweep(sweep::SweepArgs),
}

impl Command {
    /// Runs the subcommand.
    pub fn run(&self) -> Result<Exit, CliError> {
        match self {
            Command::Check(a) => a.run(),
            Command::Measure(a) => a.run(),
            Command::Map(a) => a.run(),
            Command::Jacobian(a) => a.run(),
            Command::Simulate(a) => a.run(),
            Command::Render(a) => a.run(),
            Command::Synthesize(a) => a.run(),
            Command::Export(a) => a.run(),
            Command::Report(a) => a.run(),
            Command::Robust(a) => a.run(),
            Command::Certify(a) => a.run(),
            Command::Weights(a) => a.run(),
            Command::Metric(a) => a.run(),
            Command::Figures(a) => a.run(),
            Command::Sweep(a) => a.run(),
        }
    }
}

/// How a run ends: the process exit codes other tools rely on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// 0: done; the conditions hold, the law was found, the certificate is proved.
    Success,
    /// 1: the answer is no: a condition fails, no law or metric was found, a counterexample,
    /// outside the disturbance tube.
    Fails,
    /// 2: the scenario or an argument is unusable (said on stderr).
    BadInput,
    /// 3: no answer within the run: a trajectory did not complete, the certificate is
    /// undecided.
    Incomplete,
    /// 69 (EX_UNAVAILABLE): no wgpu adapter for `render`/`figures`, not even a software
    /// one — the machine lacks a package, the input is fine.
    NoAdapter,
    /// 74 (EX_IOERR): an output file or standard output could not be written.
    OutputError,
    /// 141 (128 + SIGPIPE, as a shell reports it): standard output is a closed pipe.
    BrokenPipe,
}

impl Exit {
    /// The process exit code.
    pub fn code(self) -> u8 {
        match self {
            Exit::Success => 0,
            Exit::Fails => 1,
            Exit::BadInput => 2,
            Exit::Incomplete => 3,
            Exit::NoAdapter => 69,
            Exit::OutputError => 74,
            Exit::BrokenPipe => 141,
        }
    }

    /// [`Exit::Success`] when `ok`, else [`Exit::Fails`].
    pub fn holds(ok: bool) -> Self {
        if ok { Exit::Success } else { Exit::Fails }
    }
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> Self {
        ExitCode::from(e.code())
    }
}

/// Everything that stops a command, with its causes; [`CliError::exit`] says how it ends.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A file or folder could not be read.
    #[error(transparent)]
    Read(FileError),
    /// The scenario does not load or compile.
    #[error("in {}", path.display())]
    Scenario {
        /// The scenario file.
        path: PathBuf,
        /// What is wrong with it.
        source: Box<ScenarioError>,
    },
    /// An argument out of range, malformed, or not fitting the others.
    #[error("{0}")]
    Arg(String),
    /// A file named on the command line (the scenario for `--write`, `map --out`) could not
    /// be written; bad input, as it always was.
    #[error(transparent)]
    Save(FileError),
    /// An output file (`export --out`, the report) or folder could not be written.
    #[error(transparent)]
    Write(FileError),
    /// The synthesis found no law (the program is infeasible).
    #[error("synthesizing {}", path.display())]
    NoLaw {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: Box<SynthesisError>,
    },
    /// The synthesis could not be set up for this scenario, or its solver gave up (exit 3).
    #[error("in {}", path.display())]
    Synthesis {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: Box<SynthesisError>,
    },
    /// No metric makes the conditions hold.
    #[error(transparent)]
    NoMetric(MetricError),
    /// The metric search does not apply.
    #[error(transparent)]
    Metric(MetricError),
    /// The weight search does not apply.
    #[error(transparent)]
    Weights(#[from] WeightError),
    /// The controller could not be generated.
    #[error(transparent)]
    Codegen(#[from] CodegenError),
    /// The measurement margin could not be computed.
    #[error(transparent)]
    Robust(#[from] RobustError),
    /// The certificate could not run.
    #[error("certifying {}", path.display())]
    Certify {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: CertifyError,
    },
    /// The sweep could not be set up.
    #[error("sweeping {}", path.display())]
    Sweep {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: Box<crate::core::verify::sweep::SweepError>,
    },
    /// The certified box could not be grown.
    #[error("growing a certified box")]
    GrowBox(#[source] CertifyError),
    /// Forward invariance could not be checked.
    #[error("checking forward invariance")]
    Invariance(#[source] CertifyError),
    /// The design report could not be made.
    #[error("{0}")]
    Report(String),
    /// Figures could not be rendered.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// Standard output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// An I/O error on a named file or folder: "reading P", "writing P", "creating P".
#[derive(Debug, thiserror::Error)]
#[error("{action} {}", path.display())]
pub struct FileError {
    /// What was being done.
    pub action: &'static str,
    /// The file or folder.
    pub path: PathBuf,
    /// Why it failed.
    pub source: std::io::Error,
}

impl FileError {
    /// For `map_err`: the error of `action` on `path`.
    pub fn at(action: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |source| Self {
            action,
            path,
            source,
        }
    }
}

impl CliError {
    /// How a run that fails this way ends.
    pub fn exit(&self) -> Exit {
        match self {
            CliError::NoLaw { .. } | CliError::NoMetric(_) => Exit::Fails,
            // The solver gave up: no answer, not "no law".
            CliError::Synthesis { source, .. } if matches!(**source, SynthesisError::Solver(_)) => {
                Exit::Incomplete
            }
            CliError::Write(_) => Exit::OutputError,
            CliError::Render(RenderError::NoAdapter(_)) => Exit::NoAdapter,
            CliError::Output(OutputError::Closed) => Exit::BrokenPipe,
            CliError::Output(_) => Exit::OutputError,
            _ => Exit::BadInput,
        }
    }

    /// The message and its causes, `outer: inner: innermost`.
    pub fn chain(&self) -> String {
        let mut text = self.to_string();
        let mut cause = self.source();
        while let Some(e) = cause {
            text.push_str(": ");
            text.push_str(&e.to_string());
            cause = e.source();
        }
        text
    }
}

/// The exit of a finished run; an error is printed once on stderr, except a closed pipe,
/// which is how `… | head` ends a run and not an error.
pub fn finish(result: Result<Exit, CliError>) -> Exit {
    match result {
        Ok(exit) => exit,
        Err(e) => {
            let exit = e.exit();
            if exit != Exit::BrokenPipe {
                eprintln!("contraction-lab: error: {}", e.chain());
            }
            exit
        }
    }
}

/// Entry point used by `main`: runs the parsed command, prints errors once, maps exit codes.
pub fn main_with_args(cli: Cli) -> ExitCode {
    match cli.command {
        Some(cmd) => finish(cmd.run()).into(),
        None => ExitCode::SUCCESS,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_adapter_has_its_own_exit_and_names_the_package() {
        let e = CliError::from(RenderError::NoAdapter(wgpu::RequestAdapterError::EnvNotSet));
        assert_eq!(e.exit(), Exit::NoAdapter);
        assert_ne!(e.exit(), Exit::BadInput);
        assert_eq!(e.exit().code(), 69);
        assert!(e.chain().contains("mesa-vulkan-drivers"), "{}", e.chain());
    }

    #[test]
    fn exit_codes_keep_their_numbers() {
        let codes = [
            (Exit::Success, 0),
            (Exit::Fails, 1),
            (Exit::BadInput, 2),
            (Exit::Incomplete, 3),
            (Exit::OutputError, 74),
            (Exit::BrokenPipe, 141),
        ];
        for (exit, code) in codes {
            assert_eq!(exit.code(), code, "{exit:?}");
        }
    }

    #[test]
    fn a_closed_pipe_is_not_reported() {
        assert_eq!(finish(Err(OutputError::Closed.into())), Exit::BrokenPipe);
    }
}
