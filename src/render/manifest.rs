//! `manifest.json`, written next to the figures, and the certificate summary it shares with
//! the CLI's JSON.

use serde::Serialize;

use crate::core::analysis::ConditionsReport;
use crate::core::model::scenario::Scenario;
use crate::core::verify::certify::Certificate;
use crate::ui::Playground;

use super::{Headless, RenderError, RenderOptions};

/// The manifest written next to the figures.
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    /// Scenario name.
    pub scenario: String,
    /// Norm.
    pub norm: String,
    /// c_bar.
    pub c_bar: f64,
    /// The conditions report.
    pub conditions: ConditionsReport,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// wgpu backend.
    pub backend: String,
    /// Adapter name.
    pub adapter: String,
    /// Image size in pixels.
    pub size_px: [u32; 2],
    /// The interval certificate, when the certificate view was rendered.
    pub certificate: Option<CertificateSummary>,
}

/// The manifest's own file name.
pub const MANIFEST: &str = "manifest.json";

impl Manifest {
    /// What `pg` (analysed, and certified if the certificate view was drawn) rendered as
    /// `files` with `h`.
    pub fn of(
        sc: &Scenario,
        pg: &Playground,
        h: &Headless,
        mut files: Vec<String>,
        opts: &RenderOptions,
    ) -> Result<Self, RenderError> {
        let sys = pg.model.system.as_ref().ok_or(RenderError::NotAnalysed)?;
        let checked = pg
            .model
            .conditions
            .as_ref()
            .ok_or(RenderError::NotAnalysed)?;
        files.push(MANIFEST.into());
        let px = |points: u32| (points as f32 * opts.scale).round() as u32;
        Ok(Self {
            scenario: sc.name.clone(),
            norm: sys.norm.kind.as_str().into(),
            c_bar: sys.c_bar(),
            conditions: checked.report.clone(),
            files,
            backend: h.backend.clone(),
            adapter: h.adapter_name.clone(),
            size_px: [px(opts.width), px(opts.height)],
            certificate: pg
                .model
                .design
                .certificate
                .as_deref()
                .map(CertificateSummary::from),
        })
    }
}

/// An interval certificate in brief: the verdict, where it fails, the leaf counts, the rate.
/// One shape wherever a certificate is summarised (the manifest, `synthesize`, `certify`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CertificateSummary {
    /// "certified", "counterexample" or "undecided".
    pub verdict: &'static str,
    /// The first counterexample found.
    pub counterexample: Option<Vec<f64>>,
    /// Leaves by verdict.
    pub boxes: BoxCounts,
    /// The rate proved, c̄ − δ.
    pub rate: f64,
    /// Fraction of C_d's volume that is certified.
    pub certified_fraction: f64,
    /// Wall-clock time of the branch-and-bound.
    pub elapsed_secs: f64,
}

/// The certificate's leaves, counted by verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct BoxCounts {
    /// Certified leaves.
    pub certified: usize,
    /// Undecided leaves.
    pub undecided: usize,
    /// Leaves holding a counterexample.
    pub counterexample: usize,
}

impl From<&Certificate> for CertificateSummary {
    fn from(c: &Certificate) -> Self {
        Self {
            verdict: c.verdict.as_str(),
            counterexample: c.counterexample.as_ref().map(|x| x.x.clone()),
            boxes: BoxCounts {
                certified: c.certified,
                undecided: c.undecided,
                counterexample: c.counterexample_boxes,
            },
            rate: c.rate,
            certified_fraction: c.certified_fraction,
            elapsed_secs: c.elapsed_secs,
        }
    }
}
