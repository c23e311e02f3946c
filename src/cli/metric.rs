//! `metric`: a metric P (any n ≥ 2) for the 2-norm |x|_P with the scenario's u±, maximising the
//! rate; `--write` puts P into `[measure] metric`.

use crate::core::model::measure::NormKind;
use clap::Args;

use crate::core::design::metric::{MetricError, search_metric};
use crate::core::model::system::System;
use crate::core::verify::certify::{self, CertifyOptions, Verdict};
use crate::render::CertificateSummary;

use super::args::{Format, ScenarioArgs};
use super::output::{NominalParams, nominal_suffix, outln, print_json};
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
    /// Searches P and certifies the conditions with it: exit 0 when they are certified, 1
    /// when no P works, the sampled check fails or the certificate finds a counterexample,
    /// 3 when the certificate is undecided or cannot be run for this system.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sc = self.scenario.load()?;
        let r = search_metric(&sc, self.grid).map_err(|e| match e {
            MetricError::Infeasible(_) | MetricError::NotDefinite => CliError::NoMetric(e),
            _ => CliError::Metric(e),
        })?;
        let mut with_metric = sc.clone();
        with_metric.measure.norm = NormKind::Two;
        with_metric.measure.weights = None;
        with_metric.measure.metric = Some(r.p.iter().map(|row| row.to_vec()).collect());
        let certificate = System::new(&with_metric)
            .map_err(|e| e.to_string())
            .and_then(|sys| {
                certify::certify(&sys, &CertifyOptions::default()).map_err(|e| e.to_string())
            });
        let samples: usize = r.points.iter().sum();
        let nominal_sys = self.scenario.compile(&sc)?;
        let check_is = if r.check.parameter_samples > 0 {
            format!(
                "sampled on the check's grid at {} parameter samples of P (its corners, centre and nominal values among them), not proved",
                r.check.parameter_samples
            )
        } else {
            "sampled on the check's grid, not proved".to_string()
        };
        match self.format {
            Format::Text => {
                outln!(
                    "P = {:?}: rate {:.6} on the samples (κ = {:.3}, {:?} S+/S-/Σ points, {} round(s)){}",
                    r.p,
                    r.rate,
                    r.condition,
                    r.points,
                    r.rounds,
                    nominal_suffix(&nominal_sys)
                )?;
                outln!(
                    "check with this metric on a grid of {} points per axis ({}): {}",
                    r.check.grid,
                    if r.check.parameter_samples > 0 {
                        check_is.as_str()
                    } else {
                        "sampled, not proved"
                    },
                    if r.check.holds {
                        "all three conditions hold"
                    } else {
                        "FAILS"
                    }
                )?;
                match &certificate {
                    Ok(c) => outln!(
                        "certificate with this metric at rate {}: {} ({} certified, {} undecided boxes)",
                        c.rate,
                        c.verdict.as_str(),
                        c.certified,
                        c.undecided
                    )?,
                    Err(e) => outln!("not certified: {e}")?,
                }
            }
            _ => print_json(&MetricJson {
                search: &r,
                samples,
                check_is: &check_is,
                design: NominalParams::of(&nominal_sys),
                certificate: certificate.as_ref().ok().map(CertificateSummary::from),
                certificate_error: certificate.as_ref().err().cloned(),
            })?,
        }
        if self.write {
            self.scenario.write_back(&with_metric)?;
        }
        Ok(match &certificate {
            _ if !r.check.holds => Exit::Fails,
            Ok(c) if c.verdict == Verdict::Certified => Exit::Success,
            Ok(c) if c.verdict == Verdict::Counterexample => Exit::Fails,
            _ => Exit::Incomplete,
        })
    }
}

/// What `metric --format json` prints: the search, what its check rests on, and the
/// certificate with the metric found.
#[derive(Debug, serde::Serialize)]
struct MetricJson<'a> {
    #[serde(flatten)]
    search: &'a crate::core::design::metric::MetricSearch,
    /// Points the metric was designed on.
    samples: usize,
    /// What `check` rests on.
    check_is: &'a str,
    /// The design's samples are at the nominal parameter values (on a scenario with ranges).
    #[serde(flatten)]
    design: Option<NominalParams>,
    /// The certificate of the three conditions with the metric (none if it could not run).
    certificate: Option<CertificateSummary>,
    /// Why it could not run.
    certificate_error: Option<String>,
}
