//! The live model every view reads: [`Model`] (the system on screen, its analysis and
//! conditions, the pairs, the running jobs, the pending edit), [`Preview`] and
//! [`DesignState`].

use std::sync::Arc;

use super::PendingEdit;
use crate::core::analysis::Slice;
use crate::core::design::metric::MetricSearch;
use crate::core::design::synthesis::Synthesis;
use crate::core::design::weights::WeightSearch;
use crate::core::model::system::System;
use crate::core::verify::certify::Certificate;
use crate::core::verify::invariance::LargestBox;
use crate::core::verify::sweep::{SweepCell, SweepResult, SweepSpec};
use crate::jobs::Background;
use crate::jobs::analysis::{Analysis, AnalysisJob};
use crate::jobs::certificate::CertifyJob;
use crate::jobs::conditions::{Checked, ConditionsJob};
use crate::jobs::largest_box::GrowJob;
use crate::jobs::projection::{ProjectionJob, Worst};
use crate::jobs::sweep::{CellSink, SweepJob};
use crate::jobs::synthesis::{MetricJob, SynthesisJob};
use crate::ui::PairResult;
use crate::ui::history;

/// The host GPU's heatmap of an edit that waits to be adopted (a slider being dragged):
/// what the heatmap shows until the edit's own analysis replaces it.
#[derive(Debug, Clone)]
pub struct Preview {
    /// The image, a texture of the host's.
    pub texture: egui::TextureId,
    /// The edited system it is the map of.
    pub system: Arc<System>,
    /// Its window.
    pub slice: Slice,
    /// Whether it shows the closed loop.
    pub closed: bool,
    /// The GPU, in words.
    pub gpu: String,
}

/// Live, non-persistent state: the last good system, its analysis and running jobs.
#[derive(Default)]
pub struct Model {
    /// The last system that compiled.
    pub system: Option<Arc<System>>,
    /// The latest finished analysis.
    pub analysis: Option<Arc<Analysis>>,
    /// The latest finished check of the conditions over C_d.
    pub conditions: Option<Arc<Checked>>,
    /// The kept trajectory pairs.
    pub pairs: crate::jobs::pairs::Pairs,
    /// Status line for the user.
    pub status: String,
    /// The scenario name last shown as the title.
    pub title: String,
    /// Bumped every time `system` is replaced: results carry the generation (or the system)
    /// they were computed for, and anything older is marked or hidden.
    pub system_generation: u64,
    /// The edit that waits to be adopted: when it was made, its GPU preview, its analysis
    /// asked ahead.
    pub edit: PendingEdit,
    /// What was last published through `Platform::report` (only changes are sent).
    pub(super) published: std::collections::BTreeMap<&'static str, String>,
    /// The window and resolution the analysis is for (a view's, or the system's own).
    pub(super) requested: Option<(Slice, usize, usize)>,
    /// The analysis of the requested window, while it runs (tagged with its system
    /// generation).
    pub(super) analysis_job: Option<Background<AnalysisJob>>,
    /// The conditions check of the system on screen, while it runs (tagged with its
    /// system generation).
    pub(super) conditions_job: Option<Background<ConditionsJob>>,
    /// The requested window's analysis is still to be started.
    pub(super) analysis_due: bool,
    /// The window and resolution the heatmap asked the map for (after a pan or zoom), taken
    /// by the next poll.
    pub(super) want_window: Option<(Slice, usize, usize)>,
    /// The window and resolution the heatmap wants the worst over the hidden states for,
    /// asked each frame it shows it and taken by the next poll.
    pub(super) want_projection: Option<(Slice, usize, usize)>,
    /// The latest finished worst-over-hidden projection.
    pub projection: Option<Arc<Worst>>,
    /// The projection in progress (tagged with its system generation) and its window.
    pub(super) projection_job: Option<Background<ProjectionJob>>,
    /// The window of `projection_job`.
    pub(super) projection_job_window: Option<Slice>,
    /// Synthesis and certification in progress and their results.
    pub design: DesignState,
    /// Undo/redo of adopted edits.
    pub history: history::History,
    /// The central view's size last frame (an exported figure has it).
    pub(super) view_size: Option<egui::Vec2>,
    /// The parameter plane of the system on screen (the Parameters view), as decided so far.
    pub sweep: Option<SweepMap>,
    /// The jobs deciding its cells (one, or one shard per worker request).
    pub(super) sweep_jobs: Vec<Option<Background<SweepJob>>>,
    /// Where those jobs put each cell they decide.
    pub(super) sweep_sink: CellSink,
}

/// A parameter plane: what was asked, for which system, and the cells decided so far.
#[derive(Debug, Clone)]
pub struct SweepMap {
    /// The system it is the plane of.
    pub system: Arc<System>,
    /// The axes and cells asked for.
    pub spec: SweepSpec,
    /// The axes' ranges and what every verdict rests on (its grids are not used), or why
    /// the sweep could not be set up.
    pub plane: Result<SweepResult, String>,
    /// The cells decided, by index j·N + i.
    pub cells: Vec<Option<SweepCell>>,
}

impl SweepMap {
    /// Cells decided so far.
    pub fn decided(&self) -> usize {
        self.cells.iter().flatten().count()
    }

    /// Cells decided with verdict `v`.
    pub fn count(&self, v: crate::core::verify::certify::Verdict) -> usize {
        self.cells
            .iter()
            .flatten()
            .filter(|c| c.verdict == v)
            .count()
    }

    /// Every cell decided (or nothing to decide: the sweep could not be set up).
    pub fn done(&self) -> bool {
        self.decided() == self.cells.len()
    }
}

impl Model {
    /// The selected pair's simulation (the decay plot, the time plots, the effort).
    pub fn pair(&self) -> Option<&PairResult> {
        self.pairs.selected().map(|p| &p.result)
    }

    /// While the conditions check runs: its progress, where it knows it (in frames).
    pub(crate) fn checking(&self) -> Option<Option<f32>> {
        self.conditions_job.as_ref().map(Background::progress)
    }

    /// The finished worst-over-hidden projection if it is for `an`'s system and window.
    pub(crate) fn projection_for(&self, an: &Analysis) -> Option<Arc<Worst>> {
        self.projection
            .as_ref()
            .filter(|w| {
                Arc::ptr_eq(&w.system, &an.system) && same_window(&w.projection.slice, &an.slice)
            })
            .cloned()
    }
}

/// Two ranges equal within a thousandth of the first's width.
pub(super) fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    let w = (a[1] - a[0]).abs().max(1e-300);
    (a[0] - b[0]).abs() < 1e-3 * w && (a[1] - b[1]).abs() < 1e-3 * w
}

/// The same plotted plane and ranges (the hidden states' values aside).
pub(super) fn same_window(a: &Slice, b: &Slice) -> bool {
    a.ax == b.ax && a.ay == b.ay && close(a.x, b.x) && close(a.y, b.y)
}

/// Live design state (not persisted).
#[derive(Default)]
pub struct DesignState {
    /// A running certification (on a web worker, or a slice per frame).
    pub certifier: Option<Background<CertifyJob>>,
    /// A synthesized law's certificate waits for the analysis of that law (system
    /// generation): with one worker, the map of the system on screen comes first.
    pub certify_when_analysed: Option<u64>,
    /// The last finished certificate.
    pub certificate: Option<Arc<Certificate>>,
    /// Bumped whenever `certificate` changes (the heatmap re-rasterises its overlay).
    pub generation: u64,
    /// The last synthesis, or why it failed.
    pub synthesis: Option<Result<Synthesis, String>>,
    /// A running synthesis, tagged with the system generation it was started for: a
    /// result for an older system is not applied.
    pub synthesis_job: Option<Background<SynthesisJob>>,
    /// The last weight search.
    pub weights: Option<Result<WeightSearch, String>>,
    /// A running metric search, tagged with its system generation.
    pub metric_job: Option<Background<MetricJob>>,
    /// The last metric search.
    pub metric: Option<Result<MetricSearch, String>>,
    /// A running largest-box search, advanced a slice per frame.
    pub grower: Option<Background<GrowJob>>,
    /// The last largest box, or why there is none.
    pub largest: Option<Result<LargestBox, String>>,
    /// The measurement-error margin of the switching decision, for the current system.
    pub margin: Option<Result<crate::core::verify::robust::MeasurementMargin, String>>,
}

impl DesignState {
    /// Whether something is running.
    pub fn busy(&self) -> bool {
        self.certifier.is_some()
            || self.metric_job.is_some()
            || self.certify_when_analysed.is_some()
            || self.synthesis_job.is_some()
            || self.grower.is_some()
    }

    /// Forgets every result (a new scenario was loaded): the law, weights, boxes and
    /// certificate of the previous one must not stay beside it.
    pub fn clear_results(&mut self) {
        self.invalidate();
        self.synthesis = None;
        self.synthesis_job = None;
        self.weights = None;
        self.metric = None;
        self.metric_job = None;
        self.generation += 1;
    }

    /// Drops results that belong to another system (an edit: the certificate, the boxes).
    pub fn invalidate(&mut self) {
        self.certifier = None;
        self.certify_when_analysed = None;
        self.grower = None;
        self.largest = None;
        self.margin = None;
        if self.certificate.take().is_some() {
            self.generation += 1;
        }
    }
}
