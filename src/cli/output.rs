//! What the CLI prints: standard output that never panics ([`write_stdout`], the `out!` and
//! `outln!` macros) and every JSON document as a `Serialize` struct. The certificate
//! summary is the renderer's [`CertificateSummary`], the one shape of it everywhere.

use std::io::Write;
use std::path::Path;

use serde::Serialize;

use crate::core::analysis::ConditionsReport;
use crate::core::design::effort::PeakEffort;
use crate::core::design::synthesis::Synthesis;
use crate::core::model::system::System;
use crate::core::sim::{Bound, Distance, Trajectory};
use crate::core::verify::certify::{Certificate, LeafBox};
use crate::core::verify::invariance::Invariance;
use crate::core::verify::robust::MeasurementMargin;
use crate::jobs::pairs::DisturbedPair;

use crate::render::CertificateSummary;

use super::{CliError, FileError};

/// Why standard output could not take what was printed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// Standard output is a closed pipe (`… | head -1`): the reader has what it wanted. Not
    /// an error: the run ends quietly with [`super::Exit::BrokenPipe`].
    #[error("standard output was closed")]
    Closed,
    /// Any other write error (a full disk).
    #[error("writing to standard output")]
    Write(#[source] std::io::Error),
    /// A document could not be serialized.
    #[error("writing JSON")]
    Json(#[source] serde_json::Error),
}

/// Writes to standard output and flushes (so a closed pipe is seen at once).
pub fn write_stdout(args: std::fmt::Arguments<'_>, newline: bool) -> Result<(), OutputError> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| {
            if newline {
                out.write_all(b"\n")
            } else {
                Ok(())
            }
        })
        .and_then(|()| out.flush())
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::BrokenPipe => OutputError::Closed,
            _ => OutputError::Write(e),
        })
}

/// `print!` through [`write_stdout`]: `out!(…)?`.
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::output::write_stdout(format_args!($($t)*), false) };
}

/// `println!` through [`write_stdout`]: `outln!(…)?`.
macro_rules! outln {
    ($($t:tt)*) => { $crate::cli::output::write_stdout(format_args!($($t)*), true) };
}

pub(crate) use {out, outln};

/// Prints a document as pretty JSON.
pub fn print_json<T: Serialize>(v: &T) -> Result<(), OutputError> {
    let text = serde_json::to_string_pretty(v).map_err(OutputError::Json)?;
    outln!("{text}")
}

/// Writes an output file (a controller, the report).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    std::fs::write(path, bytes)
        .map_err(FileError::at("writing", path))
        .map_err(CliError::Write)
}

/// Creates an output folder.
pub fn create_dir(path: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(path)
        .map_err(FileError::at("creating", path))
        .map_err(CliError::Write)
}

/// What `map` prints: the grid, the range of μ and the S⁺ fraction.
#[derive(Debug, Serialize)]
pub struct MapSummary {
    /// Points along the first axis.
    pub nx: usize,
    /// Points along the second axis.
    pub ny: usize,
    /// Smallest finite μ (none when no value is finite).
    pub min: Option<f64>,
    /// Largest finite μ.
    pub max: Option<f64>,
    /// Fraction of the points in S⁺.
    pub fraction_s_plus: f64,
    /// Points where μ is undefined.
    pub undefined: usize,
    /// Time to compute the map.
    pub elapsed_secs: f64,
    /// With `--worst-over-hidden`: the hidden states, how they were sampled, and where a
    /// sample breaks condition 1 or 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_over_hidden: Option<WorstSummary>,
    /// With `--gpu`: the adapter and backend that computed it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device: Option<String>,
}

/// The hidden states of a worst-over-hidden map.
#[derive(Debug, Serialize)]
pub struct WorstSummary {
    /// The hidden states' names.
    pub states: Vec<String>,
    /// Samples per hidden state (its range in C_d, the ends included).
    pub per_axis: usize,
    /// Points where some hidden sample breaks condition 1 (μ(∂F⁺/∂x) > −c̄ on S̄⁺) or 2.
    pub breaking: usize,
}

/// What `simulate --format json` prints: the trajectories and, for pairs, |x − y| against
/// the bound (the first pair at the top level, every pair under `pairs` when there are
/// several).
#[derive(Debug, Serialize)]
pub struct SimulateJson<'a> {
    /// x then y of each run.
    pub trajectories: Vec<TrajectoryJson<'a>>,
    /// The first pair's distance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance: Option<&'a Distance>,
    /// The first pair's bound.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bound: Option<&'a Bound>,
    /// Every pair, when there are several.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pairs: Option<&'a [PairJson]>,
}

/// A trajectory, with the effort of the continuous law from the same start when the
/// scenario has one.
#[derive(Debug, Serialize)]
pub struct TrajectoryJson<'a> {
    /// The trajectory.
    #[serde(flatten)]
    pub trajectory: &'a Trajectory,
    /// ∫|u|² dt under `u_continuous`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub effort_continuous: Option<f64>,
}

/// A pair's distance and its contraction bound.
#[derive(Debug, Serialize)]
pub struct PairJson {
    /// |x(t) − y(t)|.
    pub distance: Distance,
    /// K e^{−ct}|x₀ − y₀|.
    pub bound: Bound,
}

/// What `synthesize --format json` prints: the law, the check, the certificate summary.
#[derive(Debug, Serialize)]
pub struct SynthesisJson<'a> {
    u_plus: &'a [String],
    basis: &'a [String],
    theta: &'a [Vec<f64>],
    objective: &'static str,
    effort: f64,
    /// The peak |u⁺| over S̄⁺ ∩ C_d enclosed from both sides (max-abs): `effort` is its
    /// proved upper bound.
    peak: Option<&'a PeakEffort>,
    rounds: usize,
    constraint_points: usize,
    sigma_points: usize,
    holds: bool,
    holds_on_grid: bool,
    check: &'a ConditionsReport,
    certificate: Option<CertificateSummary>,
    warnings: &'a [String],
}

impl<'a> From<&'a Synthesis> for SynthesisJson<'a> {
    fn from(s: &'a Synthesis) -> Self {
        Self {
            u_plus: &s.u_plus,
            basis: &s.basis,
            theta: &s.theta,
            objective: s.objective.as_str(),
            effort: s.effort,
            peak: s.peak.as_ref(),
            rounds: s.rounds,
            constraint_points: s.constraint_points,
            sigma_points: s.sigma_points,
            holds: s.holds,
            holds_on_grid: s.check.holds,
            check: &s.check,
            certificate: s.certificate.as_ref().map(CertificateSummary::from),
            warnings: &s.warnings,
        }
    }
}

/// What `synthesize --format toml` prints: the line to paste into a scenario.
#[derive(Debug, Serialize)]
pub struct UPlusToml<'a> {
    /// The law.
    pub u_plus: &'a [String],
}

/// What `certify --format json` prints: the summary, the counterexample's details, the
/// run's statistics and the forward invariance of C_d.
#[derive(Debug, Serialize)]
pub struct CertifyJson<'a> {
    #[serde(flatten)]
    summary: CertificateSummary,
    counterexample_condition: Option<u8>,
    counterexample_mu_lower: Option<f64>,
    /// The uncertain parameters' values at the counterexample (name → value; absent without
    /// uncertain parameters).
    #[serde(skip_serializing_if = "Option::is_none")]
    counterexample_params: Option<std::collections::BTreeMap<String, f64>>,
    /// What every verdict ranges over: name → [lo, hi] of each uncertain parameter.
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    parameter_ranges: std::collections::BTreeMap<String, [f64; 2]>,
    /// The same in words ("for every b in [4.5, 6]"; absent without uncertain parameters).
    #[serde(skip_serializing_if = "String::is_empty")]
    over_parameters: String,
    c_bar: f64,
    delta: f64,
    norm: &'static str,
    evaluated: usize,
    max_depth_reached: u32,
    budget_exhausted: bool,
    region: Vec<[f64; 2]>,
    notes: &'a [String],
    /// Every leaf box, with `--with-boxes`.
    #[serde(skip_serializing_if = "Option::is_none")]
    leaves: Option<&'a [LeafBox]>,
    forward_invariant: &'a Invariance,
}

impl<'a> CertifyJson<'a> {
    /// The document for `c`, proved for `sys` to `delta`, with C_d's invariance `inv`.
    pub fn new(
        sys: &System,
        c: &'a Certificate,
        delta: f64,
        with_boxes: bool,
        inv: &'a Invariance,
    ) -> Self {
        Self {
            summary: CertificateSummary::from(c),
            counterexample_condition: c.counterexample.as_ref().map(|x| x.condition),
            counterexample_mu_lower: c.counterexample.as_ref().map(|x| x.mu_lower),
            counterexample_params: c
                .counterexample
                .as_ref()
                .filter(|_| !c.parameter_ranges.is_empty())
                .map(|x| {
                    c.parameter_ranges
                        .iter()
                        .map(|(k, _)| k.clone())
                        .zip(x.params.iter().copied())
                        .collect()
                }),
            parameter_ranges: c.parameter_ranges.iter().cloned().collect(),
            over_parameters: c.parameter_qualifier(),
            c_bar: sys.c_bar(),
            delta,
            norm: sys.norm.kind.as_str(),
            evaluated: c.evaluated,
            max_depth_reached: c.max_depth_reached,
            budget_exhausted: c.budget_exhausted,
            region: sys.scenario.region_box(),
            notes: &c.notes,
            leaves: with_boxes.then_some(c.boxes.as_slice()),
            forward_invariant: inv,
        }
    }
}

/// What `robust` prints.
#[derive(Debug, Serialize)]
pub struct RobustJson<'a> {
    /// Scenario name.
    pub scenario: &'a str,
    /// The disturbed first pair against its tube (none without `[disturbance]` or pairs).
    pub disturbance: Option<TubeJson>,
    /// The rate kept under measurement errors of H.
    pub measurement_margin: &'a MeasurementMargin,
    /// With uncertain parameters: what the proved numbers range over and what the
    /// simulated pair used (absent without them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub parameters: Option<String>,
}

/// The disturbed pair against the contraction tube.
#[derive(Debug, Serialize)]
pub struct TubeJson {
    /// Whether the tube is a promise (the conditions are certified).
    pub promised: bool,
    /// w̄.
    pub bound: f64,
    /// G.
    pub gain_bound: f64,
    /// The rate c: the one the certificate proves, c̄ − δ.
    pub rate: f64,
    /// What the rate and the promise rest on.
    pub rests_on: &'static str,
    /// w̄ G / c.
    pub tube_radius: f64,
    /// Whether x_w stayed in the tube.
    pub inside: bool,
    /// The first sample outside the tube.
    pub outside_at: Option<f64>,
    /// When the pair first left C_d.
    pub left_cd_at: Option<f64>,
    /// Samples compared.
    pub samples: usize,
}

impl TubeJson {
    /// The tube of `d`; `promised` when the conditions are certified.
    pub fn new(d: &DisturbedPair, promised: bool) -> Self {
        Self {
            promised,
            bound: d.bound,
            gain_bound: d.gain,
            rate: d.rate,
            rests_on: "the certificate's rate c̄ − δ on C_d and the gain bound G by intervals; a promise only while both trajectories stay in C_d and the certificate is certified",
            tube_radius: d.bound * d.gain / d.rate,
            inside: d.outside_at.is_none(),
            outside_at: d.outside_at,
            left_cd_at: d.left_cd_at,
            samples: d.tube.len(),
        }
    }
}

/// What `report` prints.
#[derive(Debug, Serialize)]
pub struct ReportSummary {
    /// The HTML file written.
    pub report: String,
    /// Its size.
    pub bytes: usize,
    /// Figures embedded in it.
    pub figures: usize,
}

/// A sampled result in JSON, with what its verdict rests on beside its own fields.
#[derive(Debug, Serialize)]
pub struct Sampled<'a, T: Serialize> {
    /// The result's own fields.
    #[serde(flatten)]
    pub result: &'a T,
    /// What the verdict rests on (it is not a proof).
    pub evidence: &'a str,
}

/// Where a result was computed at the uncertain parameters' nominal values only (the
/// scenario has ranges; f and g were evaluated at `b = 5` and not over P): its JSON fields,
/// flattened into the result's (none on a scenario without ranges).
#[derive(Debug, Clone, Serialize)]
pub struct NominalParams {
    /// Always "nominal": the result rests on the nominal parameter values only.
    pub parameters: &'static str,
    /// Those values, by name.
    pub parameter_values: std::collections::BTreeMap<String, f64>,
}

impl NominalParams {
    /// The fields for `sys`, or None when it has no uncertain parameter.
    pub fn of(sys: &crate::core::model::system::System) -> Option<Self> {
        (sys.n_params() > 0).then(|| Self {
            parameters: "nominal",
            parameter_values: sys
                .uncertain_params()
                .iter()
                .map(|(k, v, _)| (k.clone(), *v))
                .collect(),
        })
    }
}

/// "at the nominal parameter values b = 5, k = 2 (not over their ranges)", or None when
/// `sys` has no uncertain parameter.
pub fn nominal_note(sys: &crate::core::model::system::System) -> Option<String> {
    (sys.n_params() > 0).then(|| {
        let parts: Vec<String> = sys
            .uncertain_params()
            .iter()
            .map(|(k, v, _)| format!("{k} = {v}"))
            .collect();
        format!(
            "at the nominal parameter values {} (not over their ranges)",
            parts.join(", ")
        )
    })
}

/// `nominal_note` as a suffix: " — at the nominal parameter values …", or empty.
pub fn nominal_suffix(sys: &crate::core::model::system::System) -> String {
    nominal_note(sys).map_or(String::new(), |n| format!(" — {n}"))
}

/// A result computed at the nominal parameter values, with [`NominalParams`]' fields.
#[derive(Debug, Serialize)]
pub struct Nominal<'a, T: Serialize> {
    /// The result's own fields.
    #[serde(flatten)]
    pub result: &'a T,
    /// "parameters": "nominal" and their values, on a scenario with ranges.
    #[serde(flatten)]
    pub nominal: Option<NominalParams>,
}
