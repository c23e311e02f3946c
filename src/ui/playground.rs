//! The playground's state: [`Playground`] holds every view's persistent settings, [`Model`]
//! the live part (the last good system, its analysis, pairs and running jobs). An edit
//! adopts a new system (`rebuild`), which bumps the generation every result is tagged with;
//! an edit waiting for the typing pause is analysed ahead on the web's workers (`Prefetch`);
//! `poll` advances the background work once per frame.

use std::sync::Arc;

use super::history;
use super::views::{conditions, decay, design, editor, heatmap, pairs, phase, timeplot};
use super::{PairResult, Platform};
use crate::core::analysis::Slice;
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;
use crate::jobs::analysis::{Analysis, AnalysisJob, Plane};
use crate::jobs::conditions::{Checked, ConditionsJob};
use crate::jobs::projection::{ProjectionJob, Worst};
use crate::jobs::{Background, FRAME_BUDGET_SECS, Poll, poll_slot};

/// The frame time (s) the background work may take together on the UI thread (web): the
/// analysis first, then the conditions check and the design assistant's jobs with what is
/// left (nothing, in the frame that read a large answer from a worker).
const IN_FRAME_SHARE_SECS: f64 = 0.012;

/// Points per axis of the first map where workers compute it (see `start_analysis`).
const FIRST_MAP_POINTS: usize = 192;

/// How long the editor waits after the last keystroke before the edit becomes the system.
pub const EDIT_PAUSE_SECS: f64 = 0.35;

/// The status line while the editor holds an error.
pub(super) const EDIT_ERROR: &str =
    "the last edit has an error; the views show the last good system";

/// The status line when a shared link's scenario does not read or compile.
pub(super) const LINK_ERROR: &str =
    "the shared link's scenario has an error; the views show Example 1";

/// The playground: editor, views and the background work behind them.
#[derive(serde::Deserialize, serde::Serialize)]
#[serde(default)]
pub struct Playground {
    /// The system editor panel.
    pub editor: editor::SystemEditor,
    /// The μ heatmap.
    pub heatmap: heatmap::HeatmapView,
    /// The phase portrait.
    pub phase: phase::PhaseView,
    /// The decay plot.
    pub decay: decay::DecayView,
    /// The conditions panel.
    pub conditions: conditions::ConditionsView,
    /// The design assistant panel.
    pub design: design::DesignView,
    /// The trajectory pairs panel.
    pub pairs: pairs::PairsView,
    /// The time plots of the selected pair.
    pub time: timeplot::TimeView,
    /// Where the scenario came from on disk (Ctrl+S writes it back there).
    pub scenario_path: Option<String>,
    /// Exported controllers use the regularised law with this ε (None: the switch).
    pub controller_eps: Option<f64>,
    /// Offset of y0 from the clicked x0.
    pub pair_offset: [f64; 2],
    /// Which central view is shown in the single-view layout.
    pub tab: Tab,
    /// Path typed in the Open field (native).
    pub open_path: String,
    /// The live state (rebuilt on load).
    #[serde(skip)]
    pub model: Model,
}

/// Central views.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
pub enum Tab {
    /// μ heatmap
    Heatmap,
    /// Phase portrait
    Phase,
    /// Decay plot
    Decay,
    /// Conditions
    Conditions,
    /// x(t), u(t), H(t) of the selected pair
    Time,
}

impl Tab {
    /// The plot views, in tab order.
    pub const PLOTS: [Tab; 4] = [Tab::Heatmap, Tab::Phase, Tab::Decay, Tab::Time];

    /// The tab's label.
    pub fn label(self) -> &'static str {
        match self {
            Tab::Heatmap => "μ heatmap",
            Tab::Phase => "Phase portrait",
            Tab::Decay => "Decay |x−y|",
            Tab::Conditions => "Conditions",
            Tab::Time => "x(t), u(t), H(t)",
        }
    }

    /// The file-name stem of the view.
    pub fn stem(self) -> &'static str {
        match self {
            Tab::Heatmap => "heatmap",
            Tab::Phase => "phase",
            Tab::Decay => "decay",
            Tab::Conditions => "conditions",
            Tab::Time => "time",
        }
    }

    /// What the view shows, as a figure's title.
    pub fn title(self) -> &'static str {
        match self {
            Tab::Heatmap => "matrix measure of the Jacobian with S⁺, S⁻, Σ and C_d",
            Tab::Phase => "phase portrait with the trajectory pairs",
            Tab::Decay => "incremental stability: |x(t) − y(t)| against K e^(−ct)|x₀ − y₀|",
            Tab::Conditions => "the conditions of Theorem 3 on C_d",
            Tab::Time => "x(t), u(t) and H(t) of the selected pair",
        }
    }
}

/// A figure's file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FigureFormat {
    /// Raster.
    Png,
    /// Vector.
    Svg,
}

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

/// The analysis of an edit that waits to be adopted, already asked of the web's workers:
/// the adoption after the typing pause takes it over instead of asking afresh, so that the
/// edit's heatmap is on screen in the frame that adopts it rather than after the answer's
/// trip past the frame the page paints meanwhile (~70–130 ms with a software rasterizer).
pub(super) struct Prefetch {
    /// The edit, compiled: it becomes the system if its scenario is the one adopted.
    system: Arc<System>,
    /// The window and resolution the analysis is for.
    window: (Slice, usize, usize),
    analysis: Ahead,
}

/// Where a [`Prefetch`]'s analysis is.
enum Ahead {
    /// On the workers.
    Asked(Box<Background<AnalysisJob>>),
    /// Answered (taken in the frame it arrived, so that its time is the worker's).
    Answered(Arc<Analysis>),
}

impl Prefetch {
    /// Takes the workers' answer if it is in. False if they failed: the analysis would go
    /// on in this thread's frames, which the typing needs, so it is given up instead.
    fn poll(&mut self) -> bool {
        let Ahead::Asked(job) = &mut self.analysis else {
            return true;
        };
        match job.poll(FRAME_BUDGET_SECS) {
            Poll::Ready(analysis) => {
                self.analysis = Ahead::Answered(Arc::new(analysis));
                true
            }
            Poll::Pending if job.on_workers() => true,
            // Back here: with its answer (read late in a frame, finished at the next poll),
            // or after a worker failed, without it.
            Poll::Pending => job.job().is_some_and(AnalysisJob::has_answer),
            Poll::Lost => false,
        }
    }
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
    pub pairs: crate::ui::trajectories::Pairs,
    /// Status line for the user.
    pub status: String,
    /// The scenario name last shown as the title.
    pub title: String,
    /// Bumped every time `system` is replaced: results carry the generation (or the system)
    /// they were computed for, and anything older is marked or hidden.
    pub system_generation: u64,
    /// When the editor was last changed, while that edit waits to be adopted.
    pub(super) edit_since: Option<f64>,
    /// Whether the pending edit changed since its preview was drawn.
    pub(super) preview_due: bool,
    /// The heatmap of the pending edit drawn by the host's GPU (see `Platform::gpu_heatmap`),
    /// shown until the edit is adopted.
    pub preview: Option<Preview>,
    /// The analysis of the pending edit, asked of the workers while it waits (see
    /// `Playground::prefetch_analysis`).
    pub(super) prefetch: Option<Prefetch>,
    /// What was last published through `Platform::report` (only changes are sent).
    pub(super) published: std::collections::BTreeMap<&'static str, String>,
    pub(super) requested: Option<(Slice, usize, usize)>,
    /// The analysis of the requested window, while it runs (tagged with its system
    /// generation).
    pub(super) analysis_job: Option<Background<AnalysisJob>>,
    /// The conditions check of the system on screen, while it runs (tagged with its
    /// system generation).
    pub(super) conditions_job: Option<Background<ConditionsJob>>,
    pub(super) pending: bool,
    /// Set by views when the map must be recomputed for a new window or resolution.
    pub want_window: Option<(Slice, usize, usize)>,
    /// Set each frame by the heatmap while it shows the worst over the hidden states: the
    /// window and resolution it wants that projection for.
    pub want_projection: Option<(Slice, usize, usize)>,
    /// The latest finished worst-over-hidden projection.
    pub projection: Option<Arc<Worst>>,
    /// The projection in progress (tagged with its system generation) and its window.
    pub(super) projection_job: Option<Background<ProjectionJob>>,
    pub(super) projection_job_window: Option<Slice>,
    /// Synthesis and certification in progress and their results.
    pub design: design::DesignState,
    /// Undo/redo of adopted edits.
    pub history: history::History,
    /// The central view's size last frame (an exported figure has it).
    pub(super) view_size: Option<egui::Vec2>,
}

impl Model {
    /// The selected pair's simulation (the decay plot, the time plots, the effort).
    pub fn pair(&self) -> Option<&PairResult> {
        self.pairs.selected().map(|p| &p.result)
    }
}

impl Default for Playground {
    fn default() -> Self {
        let sc = crate::core::model::shipped::shipped("example1");
        Self::with_scenario(&sc)
    }
}

impl Playground {
    /// A playground showing a scenario.
    pub fn with_scenario(sc: &Scenario) -> Self {
        let mut p = Self {
            editor: editor::SystemEditor::from_scenario(sc),
            heatmap: heatmap::HeatmapView::default(),
            phase: phase::PhaseView::default(),
            decay: decay::DecayView::default(),
            conditions: conditions::ConditionsView::default(),
            design: design::DesignView::default(),
            pairs: pairs::PairsView::default(),
            time: timeplot::TimeView::default(),
            scenario_path: None,
            controller_eps: None,
            pair_offset: [1.0, 1.0],
            tab: Tab::Heatmap,
            open_path: String::new(),
            model: Model::default(),
        };
        // Compiles the system, requests its analysis and simulates its first pair.
        p.rebuild();
        p
    }

    /// A playground opened from a shared link's scenario text. A link that does not compile
    /// still opens a usable page: Example 1 is the system on screen (there is no earlier
    /// good one to keep), the link's scenario is in the editor with its error where its TOML
    /// reads, and the status line says what was wrong.
    pub fn from_link(text: &str) -> Self {
        if let Some(why) = super::link::damaged(text) {
            let mut p = Self::default();
            p.model.status = format!("{LINK_ERROR}: {why}");
            return p;
        }
        let sc = match Scenario::from_toml(text) {
            Ok(sc) => sc,
            Err(e) => {
                let mut p = Self::default();
                p.model.status = format!("{LINK_ERROR}: {e}");
                return p;
            }
        };
        let p = Self::with_scenario(&sc);
        if p.model.system.is_some() {
            return p;
        }
        // Example 1's system and views, the link's editor.
        let mut p = Self {
            editor: editor::SystemEditor::from_scenario(&sc),
            ..Self::default()
        };
        // Refused: the error goes on its field and Example 1 stays the system.
        p.rebuild();
        let why = p
            .editor
            .error
            .as_ref()
            .map_or(String::new(), |e| format!(": {}", e.message));
        p.model.status = format!("{LINK_ERROR}{why}");
        p
    }

    /// A playground deserialised from a saved session: its live state is whatever the
    /// deserialiser filled in (the default scenario's), so it is dropped and the restored
    /// editor is compiled, analysed and simulated afresh; a session that no longer compiles
    /// falls back to the default scenario.
    pub fn restored(mut self) -> Self {
        self.model = Model::default();
        self.rebuild();
        if self.model.system.is_none() {
            return Self::default();
        }
        self
    }

    /// Re-reads the editor: on success the new system replaces the old one and analysis is
    /// requested; on failure the error stays on the field and the old views stay.
    pub fn rebuild(&mut self) {
        // The edit is adopted (or refused): its preview goes.
        self.model.preview = None;
        self.model.preview_due = false;
        // Taken whatever follows: it is of this edit or of none.
        let prefetch = self.model.prefetch.take();
        match self
            .editor
            .to_scenario()
            .and_then(|sc| System::new(&sc).map(|s| (sc, s)))
        {
            Ok((_, sys)) => {
                self.editor.error = None;
                self.model.history.adopt(&self.editor);
                // Whatever the status line said (a certificate, a synthesis, a pair, an
                // error) was about the system this edit replaces.
                self.model.status.clear();
                self.model.system_generation += 1;
                // A window the views asked for was in the old system's coordinates.
                self.model.want_window = None;
                self.model.design.invalidate();
                let window = self.window_for(&sys);
                let prefetched =
                    prefetch.filter(|p| p.system.scenario == sys.scenario && p.window == window);
                let sys = prefetched
                    .as_ref()
                    .map_or_else(|| Arc::new(sys), |p| Arc::clone(&p.system));
                self.model.system = Some(Arc::clone(&sys));
                let (slice, nx, ny) = window;
                self.request(slice, nx, ny);
                if let Some(prefetched) = prefetched {
                    self.take_over(prefetched);
                }
                self.rerun_pair(&sys);
            }
            Err(e) => {
                self.model.status = EDIT_ERROR.into();
                self.editor.error = Some(editor::FieldError::from(e));
            }
        }
    }

    /// The window and resolution the analysis of `sys` is asked for: the one requested,
    /// adjusted to `sys`'s states where it fits them, else `sys`'s own at 512².
    pub(super) fn window_for(&self, sys: &System) -> (Slice, usize, usize) {
        match &self.model.requested {
            Some((s, nx, ny)) if s.base.len() == sys.n && s.ax < sys.n && s.ay < sys.n => {
                (self.editor.adjust_slice(s.clone(), sys), *nx, *ny)
            }
            _ => (Slice::from_system(sys), 512, 512),
        }
    }

    /// Asks the workers for the analysis of the pending edit (`sys`, compiled from the
    /// editor, over `window`), in place of the one asked at an earlier keystroke (dropped:
    /// a worker skips it if it has not started it). Only where workers compute: threads
    /// answer as quickly after the adoption, and this thread would slow the typing.
    pub(super) fn prefetch_analysis(
        &mut self,
        sys: &Arc<System>,
        window: (Slice, usize, usize),
        platform: &dyn Platform,
    ) {
        self.model.prefetch = None;
        if platform.workers() == 0 {
            return;
        }
        let (slice, nx, ny) = window.clone();
        let job = AnalysisJob::new(Arc::clone(sys), slice, nx, ny);
        let job = Background::spawn_remote(job, self.model.system_generation, platform);
        if job.on_workers() {
            self.model.prefetch = Some(Prefetch {
                system: Arc::clone(sys),
                window,
                analysis: Ahead::Asked(Box::new(job)),
            });
        }
    }

    /// The adopted edit's analysis is the one asked for while it waited: answered, the
    /// views of this frame draw it; still on the workers, it is the running analysis.
    fn take_over(&mut self, prefetched: Prefetch) {
        self.model.pending = false;
        match prefetched.analysis {
            Ahead::Answered(analysis) => {
                self.model.analysis = Some(analysis);
                self.model.analysis_job = None;
            }
            Ahead::Asked(job) => {
                self.model.analysis_job = Some(job.retagged(self.model.system_generation));
            }
        }
    }

    pub(super) fn request(&mut self, slice: Slice, nx: usize, ny: usize) {
        self.model.requested = Some((slice, nx, ny));
        self.model.pending = true;
    }

    /// Applies a new c_bar without recompiling: re-thresholds the cached maps at once and
    /// re-checks the conditions in the background.
    pub fn set_c_bar(&mut self, c_bar: f64) {
        self.editor.c_bar = c_bar;
        // A certificate is for one rate (and H moves with c̄).
        self.model.design.invalidate();
        if let Some(sys) = &self.model.system {
            let mut s = (**sys).clone();
            s.scenario.measure.c_bar = c_bar;
            let s = Arc::new(s);
            self.model.system_generation += 1;
            if let Some(a) = &self.model.analysis {
                let mut a2 = (**a).clone();
                a2.system = Arc::clone(&s);
                let h = crate::core::analysis::h_grid(&s, a2.mu_open.clone());
                let plane = Plane::of(&s, &a2.slice, h);
                a2.h = plane.h;
                a2.sigma = plane.sigma;
                a2.sigma_kind = plane.sigma_kind;
                a2.fraction_s_plus = plane.fraction_s_plus;
                self.model.analysis = Some(Arc::new(a2));
            }
            self.model.system = Some(Arc::clone(&s));
            self.rerun_pair(&s);
            if let Some((slice, nx, ny)) = self.model.requested.clone() {
                self.request(slice, nx, ny);
            }
        }
    }

    /// Starts or advances background work; call once per frame. Work done on this thread
    /// (the web's) shares one frame budget: the analysis of the window first, then the
    /// conditions check with what is left.
    pub fn poll(&mut self, platform: &dyn Platform) {
        let frame = web_time::Instant::now();
        if let Some(prefetch) = &mut self.model.prefetch
            && !prefetch.poll()
        {
            self.model.prefetch = None;
        }
        self.adopt_wanted_window();
        self.poll_analysis(FRAME_BUDGET_SECS);
        if self.model.pending && self.model.analysis_job.is_none() {
            self.start_analysis(platform);
        }
        let left = || (IN_FRAME_SHARE_SECS - frame.elapsed().as_secs_f64()).max(0.0);
        self.poll_conditions(platform, left());
        self.poll_projection(platform, left());
        self.poll_design(platform, left());
    }

    /// Advances the worst-over-hidden projection the heatmap asked for this frame, or starts
    /// it once the window's analysis is in; one for a replaced system or another window is
    /// dropped at once.
    fn poll_projection(&mut self, platform: &dyn Platform, budget_secs: f64) {
        let wanted = self.model.want_projection.take();
        let generation = self.model.system_generation;
        let fits = |slice: &Slice| {
            wanted
                .as_ref()
                .is_some_and(|(w, _, _)| same_window(w, slice))
        };
        let stale = self
            .model
            .projection_job
            .as_ref()
            .is_some_and(|bg| bg.tag() != generation)
            || self
                .model
                .projection_job_window
                .as_ref()
                .is_some_and(|w| wanted.is_some() && !fits(w));
        if stale {
            self.model.projection_job = None;
        }
        if let Some(w) = poll_slot(&mut self.model.projection_job, budget_secs) {
            self.model.projection = Some(Arc::new(w));
        }
        let (Some(sys), Some((slice, nx, ny))) = (self.model.system.clone(), wanted.clone()) else {
            return;
        };
        let current = self
            .model
            .projection
            .as_ref()
            .is_some_and(|p| Arc::ptr_eq(&p.system, &sys) && fits(&p.projection.slice));
        let analysed = self
            .model
            .analysis
            .as_ref()
            .is_some_and(|a| Arc::ptr_eq(&a.system, &sys));
        if current || self.model.projection_job.is_some() || !analysed || sys.n < 3 {
            return;
        }
        if slice.base.len() != sys.n {
            return;
        }
        self.model.projection_job_window = Some(slice.clone());
        let job = ProjectionJob::new(sys, slice, nx, ny);
        self.model.projection_job = Some(Background::spawn_remote(job, generation, platform));
    }

    /// A window a view asked for becomes the request, unless it is the one requested.
    fn adopt_wanted_window(&mut self) {
        let Some(w) = self.model.want_window.take() else {
            return;
        };
        let same = self.model.requested.as_ref().is_some_and(|(s, nx, ny)| {
            *nx == w.1
                && *ny == w.2
                && s.ax == w.0.ax
                && s.ay == w.0.ay
                && s.base == w.0.base
                && close(s.x, w.0.x)
                && close(s.y, w.0.y)
        });
        if !same {
            self.request(w.0, w.1, w.2);
        }
    }

    /// Advances the analysis in frames, or takes a worker's answer. An older answer for
    /// the same system is still better than none (a newer window stays pending until it is
    /// done); the analysis of a system that was replaced is dropped at once.
    fn poll_analysis(&mut self, budget_secs: f64) {
        let generation = self.model.system_generation;
        let job = &mut self.model.analysis_job;
        if job.as_ref().is_some_and(|bg| bg.tag() != generation) {
            *job = None;
        }
        if let Some(a) = poll_slot(&mut self.model.analysis_job, budget_secs) {
            self.model.analysis = Some(Arc::new(a));
        }
    }

    /// Advances the conditions check of the system on screen, or starts it after the
    /// window's analysis; a check of a replaced system is dropped at once.
    fn poll_conditions(&mut self, platform: &dyn Platform, budget_secs: f64) {
        let generation = self.model.system_generation;
        let job = &mut self.model.conditions_job;
        if job.as_ref().is_some_and(|bg| bg.tag() != generation) {
            *job = None;
        }
        if let Some(checked) = poll_slot(job, budget_secs) {
            self.model.conditions = Some(Arc::new(checked));
        }
        let Some(sys) = self.model.system.clone() else {
            return;
        };
        let current = self
            .model
            .conditions
            .as_ref()
            .is_some_and(|c| Arc::ptr_eq(&c.system, &sys));
        // The check starts once the window's analysis is in: on a single worker (or core)
        // it would otherwise delay the heatmap and compete with the frame that adopts it.
        if current || self.model.conditions_job.is_some() || self.model.analysis_job.is_some() {
            return;
        }
        let bg = Background::spawn_remote(ConditionsJob::new(sys), generation, platform);
        let on_worker = bg.job().is_none();
        self.model.conditions_job = Some(bg);
        if on_worker {
            // A synchronous platform (headless rendering) has already answered.
            self.poll_conditions(platform, 0.0);
        }
    }

    /// Advances the design assistant: a slice of the box search and of the certifier, a
    /// finished synthesis.
    pub(super) fn poll_design(&mut self, platform: &dyn Platform, budget_secs: f64) {
        let design = &mut self.model.design;
        if let Some(found) = poll_slot(&mut design.grower, budget_secs) {
            platform.report(
                "largest-box",
                &serde_json::to_string(&found.region).unwrap_or_default(),
            );
            design.largest = Some(Ok(found));
        }
        if let Some(cert) = poll_slot(&mut design.certifier, budget_secs) {
            self.certificate_done(cert);
        }
        let analysed = |m: &Model| {
            m.analysis
                .as_ref()
                .is_some_and(|a| m.system.as_ref().is_some_and(|s| Arc::ptr_eq(s, &a.system)))
        };
        if let Some(generation) = self.model.design.certify_when_analysed
            && (generation != self.model.system_generation || analysed(&self.model))
        {
            self.model.design.certify_when_analysed = None;
            if generation == self.model.system_generation {
                self.start_certificate(platform);
            }
        }
        let started_for = self
            .model
            .design
            .synthesis_job
            .as_ref()
            .map(Background::tag);
        if let Some(r) = poll_slot(&mut self.model.design.synthesis_job, budget_secs) {
            self.synthesis_done(r, started_for.unwrap_or_default(), platform);
        }
        let started_for = self.model.design.metric_job.as_ref().map(Background::tag);
        if let Some(r) = poll_slot(&mut self.model.design.metric_job, budget_secs) {
            self.metric_done(r, started_for.unwrap_or_default());
        }
    }

    /// Starts the analysis of the requested window, on a worker where there are threads.
    fn start_analysis(&mut self, platform: &dyn Platform) {
        let (Some(sys), Some((slice, nx, ny))) =
            (self.model.system.clone(), self.model.requested.clone())
        else {
            return;
        };
        // A window for another number of states is not this system's.
        let slice = if slice.base.len() == sys.n && slice.ax < sys.n && slice.ay < sys.n {
            slice
        } else {
            Slice::from_system(&sys)
        };
        self.model.pending = false;
        // With workers (the web), the very first map is coarse: it is on screen sooner and
        // the frame that draws it is cheap; the heatmap then asks for its own resolution.
        // (After an edit a coarse map first was tried: 200–244 ms instead of 212–262 ms, the
        // full map then at 412–461 ms: the latency of an edit is not the map's size.)
        let (nx, ny) = if platform.workers() > 0 && self.model.analysis.is_none() {
            let coarse = (nx.min(FIRST_MAP_POINTS), ny.min(FIRST_MAP_POINTS));
            self.model.requested = Some((slice.clone(), coarse.0, coarse.1));
            coarse
        } else {
            (nx, ny)
        };
        let job = AnalysisJob::new(sys, slice, nx, ny);
        let bg = Background::spawn_remote(job, self.model.system_generation, platform);
        let on_worker = bg.job().is_none();
        self.model.analysis_job = Some(bg);
        if on_worker {
            // A synchronous platform (headless rendering) has already answered.
            self.poll_analysis(0.0);
        }
    }

    /// What each panel shows, as key/value pairs (published through [`Platform::report`];
    /// on the web, `data-*` attributes on `<body>`, which the browser test reads): the system
    /// on screen and its generation, whether the analysis, conditions and pair shown are for
    /// it, their verdicts, the certificate and the last synthesis.
    pub fn panel_truth(&self) -> Vec<(&'static str, String)> {
        let m = &self.model;
        let current = |s: &Arc<System>| m.system.as_ref().is_some_and(|c| Arc::ptr_eq(c, s));
        let mut out = vec![
            (
                "scenario",
                m.system
                    .as_ref()
                    .map_or(String::new(), |s| s.scenario.name.clone()),
            ),
            ("states", m.system.as_ref().map_or(0, |s| s.n).to_string()),
            ("system-generation", m.system_generation.to_string()),
            // What the status line says (an error among others).
            ("status", m.status.clone()),
            // The field of the system on screen, so that an edit can be seen adopted.
            (
                "f",
                m.system
                    .as_ref()
                    .map_or(String::new(), |s| s.scenario.f.join("; ")),
            ),
        ];
        let analysis = match &m.analysis {
            None => "none".to_string(),
            Some(a) if !current(&a.system) => "updating".into(),
            // With the generation it is for: an analysis that is already there when an edit
            // is adopted changes nothing else here.
            Some(a) => format!(
                "{} states, {}, {}×{}, generation {}",
                a.system.n, a.system.scenario.name, a.mu_open.nx, a.mu_open.ny, m.system_generation
            ),
        };
        let conditions = match &m.conditions {
            None => "none".to_string(),
            Some(c) if !current(&c.system) => "updating".into(),
            Some(c) => if c.report.holds { "holds" } else { "fails" }.into(),
        };
        out.push(("analysis", analysis));
        // Where a worker's analysis spent its time (the browser test prints it).
        let timing = m.analysis.as_ref().and_then(|a| {
            a.worker_secs.map(|w| {
                format!(
                    "answer {:.0} ms after the request, {:.0} ms of it in the worker; decoded in {:.0} ms",
                    a.map_secs * 1e3,
                    w * 1e3,
                    a.decode_secs * 1e3
                )
            })
        });
        out.push(("analysis-timing", timing.unwrap_or_default()));
        let preview = m.preview.as_ref().map_or("none".to_string(), |p| {
            format!(
                "{} states, {}, on {}",
                p.system.n, p.system.scenario.name, p.gpu
            )
        });
        out.push(("heatmap-preview", preview));
        out.push(("conditions", conditions));
        out.push(("pairs", m.pairs.list.len().to_string()));
        let pair = match m.pair() {
            None => "none".to_string(),
            Some(p) if !current(&p.system) => "updating".into(),
            Some(p) => format!(
                "x0={:?} y0={:?} bound={}",
                p.starts[0],
                p.starts[1],
                match p.closed.1.violated_at {
                    Some(t) => format!("violated at t={t}"),
                    None => "holds".into(),
                }
            ),
        };
        out.push(("pair", pair));
        let certificate =
            if m.design.certifier.is_some() || m.design.certify_when_analysed.is_some() {
                "running".to_string()
            } else {
                m.design
                    .certificate
                    .as_ref()
                    .map_or("none".into(), |c| c.verdict.as_str().to_string())
            };
        out.push(("certificate", certificate));
        let projection = match &m.projection {
            _ if m.projection_job.is_some() => "running".to_string(),
            None => "none".into(),
            Some(w) if !current(&w.system) => "updating".into(),
            Some(w) => format!(
                "{} of {} points break condition 1 or 2, {} of {} cells proved",
                w.breaking(),
                w.projection.open.values.len(),
                w.proved_cells(),
                w.proved.len()
            ),
        };
        out.push(("projection", projection));
        out
    }

    /// Sends what changed in [`Self::panel_truth`] since the last frame.
    pub(super) fn publish(&mut self, platform: &dyn Platform) {
        for (key, value) in self.panel_truth() {
            if self.model.published.get(key) != Some(&value) {
                platform.report(key, &value);
                self.model.published.insert(key, value);
            }
        }
    }

    /// Drops the views' cached textures, for a new egui context.
    pub fn forget_textures(&mut self) {
        self.heatmap.forget_textures();
    }

    /// Whether background work is in flight (the UI shows a spinner and keeps repainting).
    pub fn busy(&self) -> bool {
        self.model.analysis_job.is_some()
            || self.model.projection_job.is_some()
            || self.model.conditions_job.is_some()
            || self.model.pending
            || self.model.design.busy()
    }

    /// Whether all work in flight is on workers: no analysis to start, no design job, and
    /// every analysis, conditions and projection job waiting for a worker's reply.
    pub fn waiting_on_workers_only(&self) -> bool {
        fn remote<J: crate::jobs::Job>(bg: &Option<Background<J>>) -> bool {
            bg.as_ref().is_none_or(Background::on_workers)
        }
        let m = &self.model;
        !m.pending
            && !m.design.busy()
            && remote(&m.analysis_job)
            && remote(&m.conditions_job)
            && remote(&m.projection_job)
    }

    /// Progress of the in-frame analysis (web), if any.
    pub fn progress(&self) -> Option<f32> {
        self.model
            .analysis_job
            .as_ref()
            .and_then(Background::progress)
    }

    /// Progress of the in-frame conditions check (web), if any.
    pub fn conditions_progress(&self) -> Option<f32> {
        self.model
            .conditions_job
            .as_ref()
            .and_then(Background::progress)
    }
}

pub(super) fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    let w = (a[1] - a[0]).abs().max(1e-300);
    (a[0] - b[0]).abs() < 1e-3 * w && (a[1] - b[1]).abs() < 1e-3 * w
}

/// The same plotted plane and ranges (the hidden states' values aside).
pub(super) fn same_window(a: &Slice, b: &Slice) -> bool {
    a.ax == b.ax && a.ay == b.ay && close(a.x, b.x) && close(a.y, b.y)
}

/// A scenario error tied to an editor field.
impl From<ScenarioError> for editor::FieldError {
    fn from(e: ScenarioError) -> Self {
        match e {
            ScenarioError::Expr {
                field,
                message,
                span,
                ..
            } => editor::FieldError {
                field,
                message,
                span: Some(span),
            },
            other => editor::FieldError {
                field: String::new(),
                message: other.to_string(),
                span: None,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::verify::certify::Verdict;
    use crate::jobs::Resumable as _;
    use crate::ui::NoPlatform;

    #[test]
    fn without_threads_the_analysis_advances_over_frames() {
        let mut pg = Playground::default();
        assert!(pg.model.analysis.is_none());
        let mut frames = 0;
        while pg.busy() && frames < 100_000 {
            pg.poll(&NoPlatform);
            frames += 1;
        }
        assert!(frames > 1, "the jobs were split over frames");
        assert!(pg.model.analysis.is_some());
        let checked = pg
            .model
            .conditions
            .as_ref()
            .expect("the conditions were checked");
        assert!(checked.report.holds);
        let direct = crate::core::analysis::check_conditions(&checked.system, 161);
        assert_eq!(
            checked.report, direct,
            "in slices, the same report as in one go"
        );
    }

    /// Workers that answer at once, in this process, with the workers' own code.
    struct InProcessWorkers;

    struct Answered(Option<Result<Vec<u8>, String>>);

    impl crate::jobs::Reply for Answered {
        fn take(&mut self) -> Option<Result<Vec<u8>, String>> {
            self.0.take()
        }
    }

    impl Platform for InProcessWorkers {
        fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
            false
        }
        fn workers(&self) -> usize {
            3
        }
        fn post(&self, request: &crate::jobs::Request) -> Option<Box<dyn crate::jobs::Reply>> {
            // Through JSON, as a worker receives it.
            let json = serde_json::to_string(request).ok()?;
            Some(Box::new(Answered(Some(crate::jobs::serve_json(&json)))))
        }
    }

    /// Runs the playground's background work to the end on a platform.
    fn settle(pg: &mut Playground, platform: &dyn Platform) {
        for _ in 0..100_000 {
            if !pg.busy() {
                return;
            }
            pg.poll(platform);
        }
        panic!("the background work did not finish");
    }

    #[test]
    fn workers_give_the_analysis_and_conditions_of_this_thread_bit_for_bit() {
        for stem in ["example1", "three_state", "van_der_pol"] {
            let sc = crate::core::model::shipped::shipped(stem);
            let (mut here, mut remote) = (
                Playground::with_scenario(&sc),
                Playground::with_scenario(&sc),
            );
            settle(&mut here, &NoPlatform);
            settle(&mut remote, &InProcessWorkers);
            let first = remote.model.analysis.as_ref().unwrap();
            assert_eq!(
                (first.mu_open.nx, first.mu_open.ny),
                (FIRST_MAP_POINTS, FIRST_MAP_POINTS),
                "{stem}: with workers the first map is coarse"
            );
            // c̄ changed without recompiling: the worker rebuilds the system from its
            // scenario, which carries the new c̄.
            here.set_c_bar(0.9);
            remote.set_c_bar(0.9);
            settle(&mut here, &NoPlatform);
            settle(&mut remote, &InProcessWorkers);
            // The same window at the same resolution on both.
            for pg in [&mut here, &mut remote] {
                let (slice, _, _) = pg.model.requested.clone().unwrap();
                pg.request(slice, 320, 240);
            }
            settle(&mut here, &NoPlatform);
            settle(&mut remote, &InProcessWorkers);
            let (a, b) = (here.model.analysis.unwrap(), remote.model.analysis.unwrap());
            let bits = |g: &crate::core::analysis::Grid| {
                g.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            for (x, y) in [
                (&a.mu_open, &b.mu_open),
                (&a.mu_plus, &b.mu_plus),
                (&a.mu_minus, &b.mu_minus),
                (&a.h, &b.h),
            ] {
                assert_eq!((x.nx, x.ny), (320, 240));
                assert!(bits(x) == bits(y), "{stem}: a map differs");
            }
            assert_eq!(a.sigma, b.sigma, "{stem}");
            assert_eq!(a.nullclines, b.nullclines, "{stem}");
            let (c, d) = (
                here.model.conditions.unwrap(),
                remote.model.conditions.unwrap(),
            );
            assert_eq!(c.report, d.report, "{stem}: the conditions differ");
        }
    }

    #[test]
    fn a_worker_proves_the_certificate_this_thread_proves() {
        use crate::ui::views::design::DesignAction;
        // A certified 3-state design, and a gain too weak for Example 1 (a counterexample).
        let weak = {
            let mut sc = crate::core::model::shipped::shipped("example1");
            sc.u_plus = Some(vec!["-5*x2".into()]);
            sc
        };
        for sc in [
            crate::core::model::shipped::shipped("three_state_two_norm"),
            weak,
        ] {
            let certify = |platform: &dyn Platform| {
                let mut pg = Playground::with_scenario(&sc);
                settle(&mut pg, platform);
                pg.design_action(DesignAction::Certify, platform);
                let on_worker = pg
                    .model
                    .design
                    .certifier
                    .as_ref()
                    .is_some_and(|bg| bg.job().is_none());
                settle(&mut pg, platform);
                let cert = pg.model.design.certificate.clone().expect("a certificate");
                (on_worker, cert)
            };
            let (here_on_worker, here) = certify(&NoPlatform);
            let (remote_on_worker, remote) = certify(&InProcessWorkers);
            assert!(!here_on_worker && remote_on_worker, "{}", sc.name);
            assert_ne!(here.verdict, Verdict::Undecided, "{}", sc.name);
            assert_eq!(here.verdict, remote.verdict, "{}", sc.name);
            assert_eq!(here.boxes, remote.boxes, "{}: the same leaves", sc.name);
            assert_eq!(here.counterexample, remote.counterexample, "{}", sc.name);
            assert_eq!(here.obstacles, remote.obstacles, "{}", sc.name);
        }
    }

    #[test]
    fn a_worker_gives_the_worst_over_the_hidden_states_of_this_thread() {
        let sc = crate::core::model::shipped::shipped("cstr_consecutive");
        let project = |platform: &dyn Platform| {
            let mut pg = Playground::with_scenario(&sc);
            settle(&mut pg, platform);
            let slice = pg.model.analysis.as_ref().unwrap().slice.clone();
            for _ in 0..100_000 {
                // The heatmap asks for it every frame it shows it.
                pg.model.want_projection = Some((slice.clone(), 48, 40));
                pg.poll(platform);
                if pg.model.projection.is_some() && !pg.busy() {
                    break;
                }
            }
            let w = pg.model.projection.clone().expect("a projection");
            assert!(Arc::ptr_eq(&w.system, pg.model.system.as_ref().unwrap()));
            w
        };
        let (here, remote) = (project(&NoPlatform), project(&InProcessWorkers));
        let bits = |g: &crate::core::analysis::Grid| {
            g.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        };
        let (a, b) = (&here.projection, &remote.projection);
        assert_eq!((a.open.nx, a.open.ny), (48, 40));
        assert!(bits(&a.open) == bits(&b.open) && bits(&a.plus) == bits(&b.plus));
        assert!(bits(&a.minus) == bits(&b.minus));
        assert_eq!((&a.open_at, &a.closed_at), (&b.open_at, &b.closed_at));
        assert_eq!(here.proved, remote.proved);
        assert!(
            here.proved_cells() > 0,
            "the certified law has proved cells"
        );
    }

    #[test]
    fn the_metric_search_runs_on_a_worker_and_apply_puts_p_into_the_norm() {
        use crate::ui::views::design::DesignAction;
        let sc = crate::core::model::shipped::shipped("three_state_two_norm");
        let search = |platform: &dyn Platform| {
            let mut pg = Playground::with_scenario(&sc);
            settle(&mut pg, platform);
            pg.design_action(DesignAction::Metric, platform);
            settle(&mut pg, platform);
            let m = pg
                .model
                .design
                .metric
                .clone()
                .expect("a result")
                .expect("a metric");
            (pg, m)
        };
        let (_, here) = search(&NoPlatform);
        let (mut pg, remote) = search(&InProcessWorkers);
        assert_eq!(here, remote, "the worker's metric is this thread's");
        assert!(remote.check.holds, "{remote:?}");
        pg.design_action(DesignAction::ApplyMetric, &InProcessWorkers);
        let sys = pg.model.system.clone().unwrap();
        assert_eq!(sys.scenario.measure.metric.as_ref(), Some(&remote.p));
        assert_eq!(
            sys.scenario.measure.norm,
            crate::core::model::measure::NormKind::Two
        );
    }

    /// A keystroke in the editor as the frame sees it: the field changed, the edit waits.
    fn type_f(pg: &mut Playground, component: usize, text: &str, platform: &dyn Platform) {
        edit_f(pg, component, text, platform, false);
    }

    /// An edit of f made with the pointer `held` (a slider dragged) or not.
    fn edit_f(pg: &mut Playground, i: usize, text: &str, platform: &dyn Platform, held: bool) {
        pg.editor.f[i] = text.into();
        pg.model.edit_since = Some(0.0);
        pg.model.preview_due = true;
        pg.preview_edit(platform, held);
    }

    /// Workers, and a GPU that counts the previews it is asked for.
    struct WorkersAndGpu(std::cell::Cell<usize>);

    impl Platform for WorkersAndGpu {
        fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
            false
        }
        fn workers(&self) -> usize {
            InProcessWorkers.workers()
        }
        fn post(&self, request: &crate::jobs::Request) -> Option<Box<dyn crate::jobs::Reply>> {
            InProcessWorkers.post(request)
        }
        fn gpu_heatmap(
            &self,
            _request: &crate::ui::GpuHeatmapRequest<'_>,
        ) -> Option<Result<egui::TextureId, String>> {
            self.0.set(self.0.get() + 1);
            Some(Ok(egui::TextureId::User(7)))
        }
    }

    /// Workers that fail every request (a trapped wasm instance).
    struct Broken;

    impl Platform for Broken {
        fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
            false
        }
        fn workers(&self) -> usize {
            2
        }
        fn post(&self, _request: &crate::jobs::Request) -> Option<Box<dyn crate::jobs::Reply>> {
            Some(Box::new(Answered(Some(Err("trapped".into())))))
        }
    }

    #[test]
    fn an_analysis_asked_ahead_of_a_failing_worker_is_given_up_and_asked_afresh() {
        let mut pg = Playground::default();
        settle(&mut pg, &Broken);
        type_f(&mut pg, 1, "x2^2 - 5*x2", &Broken);
        assert!(pg.model.prefetch.is_some());
        pg.poll(&Broken);
        assert!(
            pg.model.prefetch.is_none(),
            "not computed in this thread's frames while typing"
        );
        pg.rebuild();
        settle(&mut pg, &Broken);
        let sys = pg.model.system.clone().unwrap();
        let a = pg.model.analysis.as_ref().unwrap();
        assert!(Arc::ptr_eq(&a.system, &sys));
        assert_eq!(a.system.scenario.f[1], "x2^2 - 5*x2");
    }

    #[test]
    fn a_preset_opened_while_an_edit_waits_replaces_the_edit() {
        let mut pg = Playground::default();
        settle(&mut pg, &InProcessWorkers);
        type_f(&mut pg, 1, "x2^2 - 5*x2", &InProcessWorkers);
        let generation = pg.model.system_generation;
        pg.load(&crate::core::model::shipped::shipped("van_der_pol"));
        assert!(
            pg.model.edit_since.is_none(),
            "nothing is left to adopt after the pause"
        );
        assert!(pg.model.prefetch.is_none());
        assert_eq!(pg.model.system_generation, generation + 1);
        settle(&mut pg, &InProcessWorkers);
        let a = pg.model.analysis.as_ref().unwrap();
        assert!(Arc::ptr_eq(&a.system, pg.model.system.as_ref().unwrap()));
        assert_eq!(a.system.scenario.name, "Van der Pol oscillator");
    }

    #[test]
    fn where_workers_compute_a_typed_edit_is_asked_ahead_and_a_held_slider_is_previewed() {
        let platform = WorkersAndGpu(std::cell::Cell::new(0));
        let mut pg = Playground::default();
        settle(&mut pg, &platform);
        edit_f(&mut pg, 1, "x2^2 - 5*x2", &platform, false);
        assert!(pg.model.prefetch.is_some() && pg.model.preview.is_none());
        assert_eq!(platform.0.get(), 0, "no shader is built for a keystroke");
        edit_f(&mut pg, 1, "x2^2 - 4*x2", &platform, true);
        assert!(
            pg.model.prefetch.is_none(),
            "nothing is asked ahead for a drag"
        );
        assert!(pg.model.preview.is_some());
        assert_eq!(platform.0.get(), 1);
    }

    #[test]
    fn a_pending_edit_is_analysed_while_it_waits_and_adopted_with_its_analysis() {
        let mut pg = Playground::default();
        settle(&mut pg, &InProcessWorkers);
        let before = pg.model.system.clone().unwrap();
        type_f(&mut pg, 1, "x2^2 - 5*", &InProcessWorkers);
        assert!(
            pg.model.prefetch.is_none(),
            "half-typed input is not analysed"
        );
        type_f(&mut pg, 1, "x2^2 - 5*x2", &InProcessWorkers);
        assert!(
            pg.model.prefetch.is_some(),
            "the compiled edit is asked for"
        );
        // A frame of the pause takes the answer in, and the system stays the old one.
        pg.poll(&InProcessWorkers);
        assert!(
            Arc::ptr_eq(pg.model.system.as_ref().unwrap(), &before),
            "the edit waits: the system on screen is still the old one"
        );
        assert!(
            pg.model
                .analysis
                .as_ref()
                .is_some_and(|a| Arc::ptr_eq(&a.system, &before)),
            "the heatmap still shows the system on screen"
        );
        pg.rebuild();
        let sys = pg.model.system.clone().unwrap();
        assert_eq!(sys.scenario.f[1], "x2^2 - 5*x2");
        let a = pg.model.analysis.clone().expect("an analysis");
        assert!(
            Arc::ptr_eq(&a.system, &sys),
            "the adopting frame has the edit's own analysis, without a poll"
        );
        assert!(
            pg.model.analysis_job.is_none() && !pg.model.pending,
            "nothing is asked again"
        );
        // The same maps as the edited scenario's analysis asked for afresh.
        let mut fresh = AnalysisJob::new(
            Arc::clone(&sys),
            a.slice.clone(),
            a.mu_open.nx,
            a.mu_open.ny,
        );
        while !fresh.advance(f64::INFINITY) {}
        let fresh = fresh.finish();
        assert_eq!(a.mu_open.values, fresh.mu_open.values);
        assert_eq!(a.mu_plus.values, fresh.mu_plus.values);
        assert_eq!(a.h.values, fresh.h.values);
        // Adopted before its answer was taken in (Enter right after the keystroke): the
        // asked analysis is the running one, and the next frame has it.
        type_f(&mut pg, 1, "x2^2 - 3*x2", &InProcessWorkers);
        pg.rebuild();
        let sys = pg.model.system.clone().unwrap();
        assert!(pg.model.analysis_job.is_some() && !pg.model.pending);
        pg.poll(&InProcessWorkers);
        let a = pg.model.analysis.as_ref().unwrap();
        assert!(Arc::ptr_eq(&a.system, &sys));
        assert_eq!(a.system.scenario.f[1], "x2^2 - 3*x2");
    }

    #[test]
    fn an_edit_that_changed_after_its_analysis_was_asked_for_is_analysed_afresh() {
        let mut pg = Playground::default();
        settle(&mut pg, &InProcessWorkers);
        type_f(&mut pg, 1, "x2^2 - 5*x2", &InProcessWorkers);
        assert!(pg.model.prefetch.is_some());
        // Changed again, and adopted before its own look-ahead (Enter in the same frame).
        pg.editor.f[1] = "x2^2 - 9*x2".into();
        pg.rebuild();
        assert!(
            pg.model.prefetch.is_none(),
            "the look-ahead went with the adoption"
        );
        let sys = pg.model.system.clone().unwrap();
        assert_eq!(sys.scenario.f[1], "x2^2 - 9*x2");
        assert!(
            pg.model
                .analysis
                .as_ref()
                .is_none_or(|a| !Arc::ptr_eq(&a.system, &sys)),
            "no analysis of another edit is shown as this one's"
        );
        settle(&mut pg, &InProcessWorkers);
        let a = pg.model.analysis.as_ref().unwrap();
        assert!(Arc::ptr_eq(&a.system, &sys));
        assert_eq!(a.system.scenario.f[1], "x2^2 - 9*x2");
        // Without workers nothing is asked ahead: typing stays light.
        let mut here = Playground::default();
        settle(&mut here, &NoPlatform);
        type_f(&mut here, 1, "x2^2 - 5*x2", &NoPlatform);
        assert!(here.model.prefetch.is_none());
    }

    #[test]
    fn a_failing_worker_hands_the_job_back_to_this_thread() {
        let mut pg = Playground::default();
        settle(&mut pg, &Broken);
        assert!(pg.model.analysis.is_some());
        assert!(pg.model.conditions.as_ref().is_some_and(|c| c.report.holds));
    }

    #[test]
    fn an_edit_drops_the_running_check_of_the_replaced_system() {
        let mut pg = Playground::default();
        for _ in 0..10_000 {
            pg.poll(&NoPlatform);
            if pg.model.conditions_job.is_some() {
                break;
            }
        }
        assert!(
            pg.model.analysis.is_some(),
            "the check starts after the analysis"
        );
        assert!(pg.model.conditions_job.is_some(), "the check started");
        let old = pg.model.system.clone().unwrap();
        pg.set_c_bar(0.7);
        pg.poll(&NoPlatform);
        let tag = pg.model.conditions_job.as_ref().map(Background::tag);
        assert!(
            tag.is_none_or(|t| t == pg.model.system_generation),
            "the replaced system's check is gone"
        );
        settle(&mut pg, &NoPlatform);
        let checked = pg.model.conditions.as_ref().unwrap();
        assert!(!Arc::ptr_eq(&checked.system, &old));
        assert_eq!(checked.report.c_bar, 0.7);
    }
}
