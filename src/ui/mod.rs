//! The egui views, shared by the desktop app, the browser build and the headless renderer.
//! One panel per file; each has `fn ui(&mut self, ui, …)`. The pure math lives in
//! [`crate::core`]; this layer may use egui and egui_plot, never wgpu directly.

pub mod app;
pub mod colormap;
pub mod compute;
pub mod conditions;
pub mod decay;
pub mod design;
pub mod editor;
pub mod export;
pub mod heatmap;
pub mod history;
pub mod pairs;
pub mod phase;
pub mod plotctl;
pub mod report;
pub mod timeplot;

use std::sync::Arc;
use std::sync::mpsc;

use crate::core::analysis::Slice;
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;
use compute::{Analysis, AnalysisJob};
pub use pairs::{PairResult, simulate_pair};

/// What the host platform provides (threads natively, URL and storage on the web).
pub trait Platform {
    /// Runs a job on another thread; returns false where threads are unavailable (web), in
    /// which case the playground advances jobs a few rows per frame.
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool;
    /// Publishes a shareable link for the scenario (web: the URL hash). Returns the link.
    fn share(&self, _scenario_toml: &str) -> Option<String> {
        None
    }
    /// Shows the scenario's name where the platform can (web: the page title).
    fn show_title(&self, _title: &str) {}
    /// Publishes an outcome for automation and assistive tools (web: a `data-KEY`
    /// attribute on the page body, e.g. `data-certificate="certified"`).
    fn report(&self, _key: &str, _value: &str) {}
    /// Saves a file the user asked for (native: the path it came from, else a save
    /// dialog; web: a download). Returns what to tell the user now; a dialog's outcome comes
    /// later through [`Self::take_saved`].
    fn save_file(&self, _file: SaveRequest) -> Result<String, String> {
        Err("saving files is not available here".into())
    }
    /// Where a save dialog's file went (or why it did not), once the dialog closed.
    fn take_saved(&self) -> Option<Result<String, String>> {
        None
    }
    /// Starts picking a scenario file to open (web: an upload); false where the platform has
    /// no picker, in which case the playground offers a path field.
    fn pick_scenario(&self) -> bool {
        false
    }
    /// A picked file (name, text), once it has been read.
    fn take_picked(&self) -> Option<(String, String)> {
        None
    }
    /// Reads a scenario file by path (native).
    fn read_scenario(&self, _path: &str) -> Result<String, String> {
        Err("opening files by path is not available here".into())
    }
}

/// A file to save: its suggested name (after the scenario), MIME type and bytes, and the
/// path to write without asking (a scenario opened from a file, saved back with Ctrl+S).
#[derive(Debug, Clone)]
pub struct SaveRequest {
    /// Suggested file name, e.g. `example_1-decay.svg`.
    pub name: String,
    /// MIME type (the web download's).
    pub mime: &'static str,
    /// The content.
    pub bytes: Vec<u8>,
    /// Write here without a dialog.
    pub path: Option<String>,
}

impl SaveRequest {
    /// A file to save through the dialog (or download).
    pub fn new(name: String, mime: &'static str, bytes: Vec<u8>) -> Self {
        Self {
            name,
            mime,
            bytes,
            path: None,
        }
    }
}

/// A platform without threads or files (headless renderer, tests).
pub struct NoPlatform;

impl Platform for NoPlatform {
    fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
        false
    }
}

/// A platform that runs jobs synchronously to completion (headless rendering, tests).
pub struct Synchronous;

impl Platform for Synchronous {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        job();
        true
    }
}

/// The colour of lines and markers that must read on the background (Σ, equilibria,
/// crossings): black on the light theme, white on the dark one.
pub fn ink(visuals: &egui::Visuals) -> egui::Color32 {
    if visuals.dark_mode {
        egui::Color32::WHITE
    } else {
        egui::Color32::BLACK
    }
}

/// Marks a view whose results are for an older system than the one in the editor (its
/// analysis is still running): "updating…", so that no stale panel passes for current.
pub fn stale_marker(ui: &mut egui::Ui, model: &Model, shown: &Arc<System>) {
    let current = model.system.as_ref().is_some_and(|s| Arc::ptr_eq(s, shown));
    if !current {
        ui.colored_label(
            ui.visuals().warn_fg_color,
            "updating… (this panel still shows the previous system)",
        );
    }
}

/// How long the editor waits after the last keystroke before the edit becomes the system.
pub const EDIT_PAUSE_SECS: f64 = 0.35;

/// The status line while the editor holds an error.
const EDIT_ERROR: &str = "the last edit has an error; the views show the last good system";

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
    /// Final time of launched pairs (s).
    pub pair_t_end: f64,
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
            Tab::Heatmap => "matrix measure of the Jacobian with S+, S-, Σ and C_d",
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

/// Live, non-persistent state: the last good system, its analysis and running jobs.
#[derive(Default)]
pub struct Model {
    /// The last system that compiled.
    pub system: Option<Arc<System>>,
    /// The latest finished analysis.
    pub analysis: Option<Arc<Analysis>>,
    /// The kept trajectory pairs.
    pub pairs: pairs::Pairs,
    /// Status line for the user.
    pub status: String,
    /// The scenario name last shown as the title.
    pub title: String,
    /// Bumped every time `system` is replaced: results carry the generation (or the system)
    /// they were computed for, and anything older is marked or hidden.
    pub system_generation: u64,
    /// When the editor was last changed, while that edit waits to be adopted.
    edit_since: Option<f64>,
    /// What was last published through `Platform::report` (only changes are sent).
    published: std::collections::BTreeMap<&'static str, String>,
    generation: u64,
    requested: Option<(Slice, usize, usize)>,
    local_job: Option<AnalysisJob>,
    receiver: Option<mpsc::Receiver<Analysis>>,
    running: bool,
    pending: bool,
    /// Set by views when the map must be recomputed for a new window or resolution.
    pub want_window: Option<(Slice, usize, usize)>,
    /// Synthesis and certification in progress and their results.
    pub design: design::DesignState,
    /// Undo/redo of adopted edits.
    pub history: history::History,
    /// The central view's size last frame (an exported figure has it).
    view_size: Option<egui::Vec2>,
}

impl Model {
    /// The selected pair's simulation (the decay plot, the time plots, the effort).
    pub fn pair(&self) -> Option<&PairResult> {
        self.pairs.selected().map(|p| &p.result)
    }
}

impl Default for Playground {
    fn default() -> Self {
        let sc = crate::core::model::reference::shipped("example1");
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
            pair_t_end: sc.pairs.first().map_or(5.0, |p| p.t_end),
            tab: Tab::Heatmap,
            open_path: String::new(),
            model: Model::default(),
        };
        // Compiles the system, requests its analysis and simulates its first pair.
        p.rebuild();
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
        match self
            .editor
            .to_scenario()
            .and_then(|sc| System::new(&sc).map(|s| (sc, s)))
        {
            Ok((_, sys)) => {
                self.editor.error = None;
                self.model.history.adopt(&self.editor);
                if self.model.status.starts_with(EDIT_ERROR) {
                    self.model.status.clear();
                }
                self.model.system_generation += 1;
                // A window the views asked for was in the old system's coordinates.
                self.model.want_window = None;
                self.model.design.invalidate();
                let sys = Arc::new(sys);
                let slice = self
                    .model
                    .requested
                    .as_ref()
                    .filter(|(s, _, _)| s.base.len() == sys.n && s.ax < sys.n && s.ay < sys.n)
                    .map(|(s, nx, ny)| (self.editor.adjust_slice(s.clone(), &sys), *nx, *ny))
                    .unwrap_or_else(|| (Slice::from_system(&sys), 512, 512));
                self.model.system = Some(Arc::clone(&sys));
                self.request(slice.0, slice.1, slice.2);
                self.rerun_pair(&sys);
            }
            Err(e) => {
                self.model.status = EDIT_ERROR.into();
                self.editor.error = Some(editor::FieldError::from(e));
            }
        }
    }

    fn request(&mut self, slice: Slice, nx: usize, ny: usize) {
        self.model.generation += 1;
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
            s.c_bar = c_bar;
            s.scenario.measure.c_bar = c_bar;
            let s = Arc::new(s);
            self.model.system_generation += 1;
            if let Some(a) = &self.model.analysis {
                let mut a2 = (**a).clone();
                a2.system = Arc::clone(&s);
                a2.h = compute::h_grid(&s, &a2.mu_open);
                a2.sigma = crate::core::analysis::sigma_polylines(&a2.h);
                a2.sigma_kind = compute::classify_sigma(&s, &a2.slice, &a2.sigma);
                a2.fraction_s_plus = crate::core::analysis::fractions(&a2.h).s_plus;
                self.model.analysis = Some(Arc::new(a2));
            }
            self.model.system = Some(Arc::clone(&s));
            self.rerun_pair(&s);
            if let Some((slice, nx, ny)) = self.model.requested.clone() {
                self.request(slice, nx, ny);
            }
        }
    }

    /// Re-simulates every kept pair for a new system (the scenario's own pairs when the
    /// number of states changed).
    fn rerun_pair(&mut self, sys: &Arc<System>) {
        self.model.pairs.rerun(sys, self.pair_t_end.max(1e-3));
    }

    /// Simulates a pair from x0 and y0 (forward in time) and keeps it beside the others.
    pub fn launch_pair(&mut self, x0: &[f64], y0: &[f64]) {
        self.add_pair(x0, y0, false);
    }

    /// Replaces every kept pair by one from x0 and y0 (the headless renderer's pair).
    pub fn keep_only_pair(&mut self, x0: &[f64], y0: &[f64]) {
        self.model.pairs = pairs::Pairs::default();
        self.add_pair(x0, y0, false);
    }

    fn add_pair(&mut self, x0: &[f64], y0: &[f64], backward: bool) {
        let Some(sys) = &self.model.system else {
            return;
        };
        if x0.len() != sys.n || y0.len() != sys.n {
            self.model.status = format!("a pair needs {} coordinates each", sys.n);
            return;
        }
        let r = simulate_pair(sys, [x0, y0], self.pair_t_end.max(1e-3), backward);
        self.model.status = format!(
            "pair from x₀ = ({}){}: {}",
            x0.iter().map(|v| number(*v)).collect::<Vec<_>>().join(", "),
            if backward { ", backward in time" } else { "" },
            r.x.termination.message
        );
        if self.model.pairs.add(r) {
            self.model.status.push_str(&format!(
                " (at most {} pairs are kept: the oldest was dropped)",
                pairs::Pairs::MAX
            ));
        }
    }

    /// Carries out what the pairs panel asked for.
    pub fn pair_action(&mut self, action: pairs::PairAction, platform: &dyn Platform) {
        use pairs::PairAction;
        match action {
            PairAction::Add { x0, y0, backward } => self.add_pair(&x0, &y0, backward),
            PairAction::Select(id) => self.model.pairs.selected = Some(id),
            PairAction::Toggle(id) => {
                if let Some(p) = self.model.pairs.list.iter_mut().find(|p| p.id == id) {
                    p.visible = !p.visible;
                }
            }
            PairAction::Remove(id) => self.model.pairs.remove(id),
            PairAction::Rerun => {
                if let Some(sys) = self.model.system.clone() {
                    self.rerun_pair(&sys);
                }
            }
            PairAction::ExportCsv(id) => {
                let Some(p) = self.model.pairs.list.iter().find(|p| p.id == id) else {
                    return;
                };
                let name = format!(
                    "{}-pair-{}.csv",
                    sanitize(&p.result.system.scenario.name),
                    id + 1
                );
                let csv = pairs::trajectory_csv(&p.result);
                self.save_file(
                    platform,
                    SaveRequest::new(name, "text/csv", csv.into_bytes()),
                );
            }
        }
    }

    /// Starts or advances background work; call once per frame.
    pub fn poll(&mut self, platform: &dyn Platform) {
        if let Some(w) = self.model.want_window.take() {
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
        self.receive();
        self.poll_design(platform);
        if let Some(job) = &mut self.model.local_job
            && let Some(a) = job.step(0.008)
        {
            self.model.analysis = Some(Arc::new(a));
            self.model.local_job = None;
            self.model.running = false;
        }
        if self.model.pending && !self.model.running {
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
            self.model.running = true;
            // At most ~2e5 grid points, so that the check stays interactive (also on the web,
            // where it runs in one frame): 161² in 2-D, 58³ in 3-D, 21⁴ in 4-D.
            let grid = (2.0e5f64.powf(1.0 / sys.n as f64).floor() as usize).clamp(3, 161);
            let job = AnalysisJob::new(sys, self.model.generation, slice, nx, ny, grid);
            // The job goes through a slot, so that a platform without threads (web) hands it
            // back to be advanced a few rows per frame instead.
            let slot = Arc::new(std::sync::Mutex::new(Some(job)));
            let (tx, rx) = mpsc::channel();
            self.model.receiver = Some(rx);
            let worker_slot = Arc::clone(&slot);
            let spawned = platform.spawn(Box::new(move || {
                let job = worker_slot.lock().ok().and_then(|mut s| s.take());
                if let Some(mut job) = job {
                    let _ = tx.send(job.step(f64::INFINITY).expect("an unbounded step finishes"));
                }
            }));
            if spawned {
                // A synchronous platform (headless rendering) has already answered.
                self.receive();
            } else {
                self.model.receiver = None;
                self.model.local_job = slot.lock().ok().and_then(|mut s| s.take());
                self.model.running = self.model.local_job.is_some();
            }
        }
    }

    /// Advances the design assistant: a certification slice, a finished synthesis.
    fn poll_design(&mut self, platform: &dyn Platform) {
        if let Some(g) = &mut self.model.design.grower
            && let Some(found) = g.step_for(0.008)
        {
            self.model.design.grower = None;
            platform.report(
                "largest-box",
                &serde_json::to_string(&found.region).unwrap_or_default(),
            );
            self.model.design.largest = Some(Ok(found));
        }
        if let Some(c) = &mut self.model.design.certifier
            && c.step_for(0.008)
        {
            self.finish_certificate();
        }
        let done = self
            .model
            .design
            .synthesis_rx
            .as_ref()
            .and_then(|rx| match rx.try_recv() {
                Ok(r) => Some(Some(r)),
                Err(mpsc::TryRecvError::Empty) => None,
                Err(mpsc::TryRecvError::Disconnected) => Some(None),
            });
        if let Some(r) = done {
            self.model.design.synthesis_rx = None;
            if let Some(r) = r {
                self.synthesis_done(r, platform);
            }
        }
    }

    fn finish_certificate(&mut self) {
        if let Some(c) = self.model.design.certifier.take() {
            let cert = c.finish();
            self.model.status = format!(
                "certificate: {} ({} certified, {} undecided boxes)",
                cert.verdict.as_str(),
                cert.certified,
                cert.undecided
            );
            self.model.design.certificate = Some(Arc::new(cert));
            self.model.design.generation += 1;
        }
    }

    /// Runs what the design panel asked for.
    pub fn design_action(&mut self, action: design::DesignAction, platform: &dyn Platform) {
        use crate::core::design::synthesis::{Basis, SynthesisOptions, synthesize};
        match action {
            design::DesignAction::Stop => self.finish_certificate(),
            design::DesignAction::Margin => {
                let required = match &self.model.design.certificate {
                    Some(c) if c.verdict == crate::core::verify::certify::Verdict::Certified => {
                        c.rate
                    }
                    _ => 0.5 * self.editor.c_bar,
                };
                self.model.design.margin = self.model.system.as_ref().map(|sys| {
                    crate::core::verify::robust::measurement_margin(sys, required, 1500)
                        .map_err(|e| e.to_string())
                });
            }
            design::DesignAction::Weights => {
                self.model.design.weights = self.model.system.as_ref().map(|sys| {
                    crate::core::design::weights::search_weights(sys, 61).map_err(|e| e.to_string())
                });
            }
            design::DesignAction::ApplyWeights => {
                if let Some(Ok(w)) = &self.model.design.weights {
                    self.editor.weighting = editor::Weighting::Diagonal;
                    self.editor.weights = w
                        .weights
                        .iter()
                        .map(|v| format!("{:.6}", v))
                        .collect::<Vec<_>>()
                        .join(", ");
                    self.rebuild();
                }
            }
            design::DesignAction::GrowBox => {
                let Some(sys) = self.model.system.clone() else {
                    return;
                };
                let centre = if self.design.around.trim().is_empty() {
                    sys.scenario
                        .region_box()
                        .iter()
                        .map(|r| 0.5 * (r[0] + r[1]))
                        .collect()
                } else {
                    let parsed: Result<Vec<f64>, _> = self
                        .design
                        .around
                        .split(',')
                        .map(|p| p.trim().parse::<f64>())
                        .collect();
                    match parsed {
                        Ok(v) if v.len() == sys.n && v.iter().all(|x| x.is_finite()) => v,
                        _ => {
                            self.model.design.largest = Some(Err(format!(
                                "type {} comma-separated numbers (one per state)",
                                sys.n
                            )));
                            return;
                        }
                    }
                };
                let opts = crate::core::verify::certify::CertifyOptions {
                    delta: self.design.delta,
                    max_depth: self.design.max_depth.min(30),
                    time_limit_secs: 1.0,
                    ..Default::default()
                };
                match crate::core::verify::invariance::BoxGrower::new(sys, &centre, 4.0, opts) {
                    Ok(g) => {
                        self.model.design.grower = Some(g);
                        self.model.design.largest = None;
                    }
                    Err(e) => self.model.design.largest = Some(Err(e.to_string())),
                }
            }
            design::DesignAction::Certify => self.start_certificate(),
            design::DesignAction::Synthesize => {
                let sc = match self.editor.to_scenario() {
                    Ok(sc) => sc,
                    Err(e) => {
                        self.model.design.synthesis =
                            Some(Err(format!("fix the system first: {e}")));
                        return;
                    }
                };
                let basis = match Basis::parse(&self.design.basis) {
                    Ok(b) => b,
                    Err(e) => {
                        self.model.design.synthesis = Some(Err(format!("basis: {e}")));
                        return;
                    }
                };
                let opts = SynthesisOptions {
                    basis,
                    objective: self.design.objective,
                    // The playground certifies afterwards, a slice per frame.
                    certify: None,
                    ..Default::default()
                };
                self.model.design.synthesis_for = self.model.system_generation;
                let run = move || synthesize(&sc, &opts).map_err(|e| e.to_string());
                // Through a slot, so that a platform without threads runs it here instead.
                let slot = Arc::new(std::sync::Mutex::new(Some(run)));
                let (tx, rx) = mpsc::channel();
                let worker = Arc::clone(&slot);
                let spawned = platform.spawn(Box::new(move || {
                    if let Some(run) = worker.lock().ok().and_then(|mut s| s.take()) {
                        let _ = tx.send(run());
                    }
                }));
                if spawned {
                    // A synchronous platform has already answered; a thread answers later.
                    self.model.design.synthesis_rx = Some(rx);
                    self.poll_design(platform);
                } else if let Some(run) = slot.lock().ok().and_then(|mut s| s.take()) {
                    // No threads (web): the LP runs in this frame.
                    self.synthesis_done(run(), platform);
                }
            }
        }
    }

    fn synthesis_done(
        &mut self,
        r: Result<crate::core::design::synthesis::Synthesis, String>,
        platform: &dyn Platform,
    ) {
        if self.model.design.synthesis_for != self.model.system_generation {
            // The system changed while the LP ran: its law is for another system.
            self.model.status =
                "a synthesis finished for a system that has changed since; it was discarded".into();
            return;
        }
        match &r {
            Ok(s) => {
                platform.report("synthesis", &s.u_plus.join("; "));
            }
            Err(e) => platform.report("synthesis", &format!("error: {e}")),
        }
        match &r {
            Ok(s) => {
                self.editor.u_plus = s.u_plus.clone();
                // Recompiles, re-analyses and re-runs the pair with the new law.
                self.rebuild();
                self.model.status = format!("synthesized u+ = {}", s.u_plus.join(", "));
                self.start_certificate();
            }
            Err(e) => self.model.status = format!("synthesis failed: {e}"),
        }
        self.model.design.synthesis = Some(r);
    }

    fn start_certificate(&mut self) {
        use crate::core::verify::certify::{Certifier, CertifyOptions};
        let Some(sys) = self.model.system.clone() else {
            return;
        };
        let opts = CertifyOptions {
            delta: self.design.delta,
            max_depth: self.design.max_depth,
            time_limit_secs: self.design.time_limit_secs,
            stop_at_counterexample: false,
            ..Default::default()
        };
        match Certifier::new(&sys, opts) {
            Ok(c) => {
                self.model.design.certifier = Some(c);
                self.model.design.certificate = None;
                self.model.design.generation += 1;
            }
            Err(e) => self.model.status = format!("cannot certify: {e}"),
        }
    }

    /// Takes a finished analysis from the worker, if one has arrived.
    fn receive(&mut self) {
        let Some(rx) = &self.model.receiver else {
            return;
        };
        match rx.try_recv() {
            Ok(a) => {
                self.model.running = false;
                self.model.receiver = None;
                // An older answer is still better than none; a newer request stays pending.
                self.model.analysis = Some(Arc::new(a));
            }
            Err(mpsc::TryRecvError::Empty) => {}
            Err(mpsc::TryRecvError::Disconnected) => {
                self.model.running = false;
                self.model.receiver = None;
            }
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
        ];
        let (analysis, conditions) = match &m.analysis {
            None => ("none".to_string(), "none".to_string()),
            Some(a) if !current(&a.system) => ("updating".into(), "updating".into()),
            Some(a) => (
                format!("{} states, {}", a.system.n, a.system.scenario.name),
                if a.conditions.holds { "holds" } else { "fails" }.into(),
            ),
        };
        out.push(("analysis", analysis));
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
        let certificate = if m.design.certifier.is_some() {
            "running".to_string()
        } else {
            m.design
                .certificate
                .as_ref()
                .map_or("none".into(), |c| c.verdict.as_str().to_string())
        };
        out.push(("certificate", certificate));
        out
    }

    /// Sends what changed in [`Self::panel_truth`] since the last frame.
    fn publish(&mut self, platform: &dyn Platform) {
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
        self.model.running || self.model.pending || self.model.design.busy()
    }

    /// Progress of the in-frame job (web), if any.
    pub fn progress(&self) -> Option<f32> {
        self.model.local_job.as_ref().map(AnalysisJob::progress)
    }

    /// Draws the whole playground: editor on the left, views in the centre.
    pub fn ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        self.poll(platform);
        if let Some((name, text)) = platform.take_picked() {
            self.open_text(&name, &text);
        }
        if let Some(outcome) = platform.take_saved() {
            self.model.status = match outcome {
                Ok(path) => format!("saved {path}"),
                Err(e) => e,
            };
        }
        if let Some(sys) = &self.model.system
            && self.model.title != sys.scenario.name
        {
            self.model.title = sys.scenario.name.clone();
            platform.show_title(&format!("{} — contraction-lab", self.model.title));
        }
        self.shortcuts_ui(ui, platform);
        egui::Panel::top("menu").show(ui, |ui| self.menu_ui(ui, platform));
        egui::Panel::bottom("status").show(ui, |ui| {
            ui.horizontal(|ui| {
                if self.busy() {
                    ui.spinner();
                    match self.progress() {
                        Some(p) => ui.label(format!("computing… {:.0}%", 100.0 * p)),
                        None => ui.label("computing…"),
                    };
                }
                if let Some(a) = &self.model.analysis {
                    ui.label(format!(
                        "{}×{} map in {:.1} ms · S+ covers {:.1}% of the window",
                        a.mu_open.nx,
                        a.mu_open.ny,
                        a.map_secs * 1e3,
                        100.0 * a.fraction_s_plus
                    ));
                }
                ui.separator();
                ui.label(plain(&self.model.status));
            });
        });
        egui::Panel::bottom("pairs")
            .resizable(true)
            .default_size(150.0)
            .show(ui, |ui| {
                let settings = pairs::PairSettings {
                    t_end: &mut self.pair_t_end,
                    offset: &mut self.pair_offset,
                };
                if let Some(action) = self.pairs.ui(ui, &self.model, settings) {
                    self.pair_action(action, platform);
                }
            });
        egui::Panel::left("editor")
            .resizable(true)
            .default_size(340.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let change = self.editor.ui(ui, self.model.system.as_deref());
                    let now = ui.input(|i| i.time);
                    match change {
                        editor::Change::None => {}
                        editor::Change::CBar(c) => self.set_c_bar(c),
                        // Adopted after a pause in typing (or on Enter), so that half-typed
                        // input never becomes the system.
                        editor::Change::System => self.model.edit_since = Some(now),
                    }
                    if let Some(since) = self.model.edit_since {
                        let enter = ui.input(|i| i.key_pressed(egui::Key::Enter));
                        if enter || now - since >= EDIT_PAUSE_SECS {
                            self.model.edit_since = None;
                            self.rebuild();
                        } else {
                            ui.ctx()
                                .request_repaint_after(std::time::Duration::from_secs_f64(
                                    EDIT_PAUSE_SECS - (now - since),
                                ));
                        }
                    }
                });
            });
        egui::Panel::right("conditions")
            .resizable(true)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    if let Some(jump) = self.conditions.ui(ui, &self.model) {
                        self.heatmap.jump_to(jump);
                        self.tab = Tab::Heatmap;
                    }
                    ui.separator();
                    if let Some(action) = self.design.ui(ui, &self.model) {
                        self.design_action(action, platform);
                        self.tab = Tab::Heatmap;
                    }
                });
            });
        egui::CentralPanel::default().show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.tab, Tab::Heatmap, "μ heatmap");
                ui.selectable_value(&mut self.tab, Tab::Phase, "Phase portrait");
                ui.selectable_value(&mut self.tab, Tab::Decay, "Decay |x−y|");
                ui.selectable_value(&mut self.tab, Tab::Time, "x(t), u(t), H(t)");
            });
            ui.separator();
            self.model.view_size = Some(ui.available_size());
            self.view_ui(ui, self.tab);
        });
        self.publish(platform);
        if self.busy() {
            ui.ctx().request_repaint();
        }
    }

    /// Draws one view filling the available space (used by the tabs and the headless renderer).
    pub fn view_ui(&mut self, ui: &mut egui::Ui, tab: Tab) {
        match tab {
            Tab::Heatmap => self.heatmap.ui(ui, &mut self.model),
            Tab::Phase => {
                if let Some(click) = self.phase.ui(ui, &mut self.model) {
                    let y0: Vec<f64> = click
                        .iter()
                        .enumerate()
                        .map(|(i, v)| {
                            let (ax, ay) = self
                                .model
                                .analysis
                                .as_ref()
                                .map_or((0, 1), |a| (a.slice.ax, a.slice.ay));
                            if i == ax {
                                v + self.pair_offset[0]
                            } else if i == ay {
                                v + self.pair_offset[1]
                            } else {
                                *v
                            }
                        })
                        .collect();
                    self.launch_pair(&click, &y0);
                }
            }
            Tab::Decay => self.decay.ui(ui, &self.model),
            Tab::Conditions => {
                let _ = self.conditions.ui(ui, &self.model);
            }
            Tab::Time => self.time.ui(ui, &self.model),
        }
    }

    /// Draws one view as a figure: its plot without controls or readouts, titled with the
    /// scenario and what the view shows (the export's and the headless renderer's content).
    pub fn figure_ui(&mut self, ui: &mut egui::Ui, tab: Tab, title: &str) {
        let name = self
            .model
            .system
            .as_ref()
            .map_or(String::new(), |s| s.scenario.name.clone());
        ui.heading(plain(&format!("{name} — {title}")));
        match tab {
            Tab::Heatmap => self.heatmap.figure(ui, &mut self.model),
            Tab::Phase => self.phase.figure(ui, &mut self.model),
            Tab::Decay => self.decay.figure(ui, &self.model),
            Tab::Conditions => {
                let _ = self.conditions.ui(ui, &self.model);
            }
            Tab::Time => self.time.figure(ui, &self.model),
        }
    }

    /// A view drawn as a figure in a fresh context of `size_pts` points (the views' cached
    /// textures belong to one context, so they are dropped before and after).
    pub fn figure(
        &mut self,
        tab: Tab,
        size_pts: egui::Vec2,
        pixels_per_point: f32,
    ) -> export::Figure {
        self.figure_titled(tab, tab.title(), size_pts, pixels_per_point)
    }

    /// [`Self::figure`] with a title of its own.
    pub fn figure_titled(
        &mut self,
        tab: Tab,
        title: &str,
        size_pts: egui::Vec2,
        pixels_per_point: f32,
    ) -> export::Figure {
        self.forget_textures();
        let fig = export::Figure::draw(size_pts, pixels_per_point, |ui| {
            egui::CentralPanel::default().show(ui, |ui| self.figure_ui(ui, tab, title));
        });
        self.forget_textures();
        fig
    }

    /// Exports the current view as a figure file named after the scenario.
    pub fn export(&mut self, platform: &dyn Platform, format: FigureFormat) {
        let size = self
            .model
            .view_size
            .unwrap_or(egui::vec2(900.0, 640.0))
            .max(egui::vec2(320.0, 240.0));
        let tab = self.tab;
        let stem = format!("{}-{}", self.scenario_stem(), tab.stem());
        let fig = self.figure(tab, size, 2.0);
        let request = match format {
            FigureFormat::Png => match fig.to_png() {
                Ok(png) => SaveRequest::new(format!("{stem}.png"), "image/png", png),
                Err(e) => {
                    self.model.status = format!("PNG export failed: {e}");
                    return;
                }
            },
            FigureFormat::Svg => SaveRequest::new(
                format!("{stem}.svg"),
                "image/svg+xml",
                fig.to_svg().into_bytes(),
            ),
        };
        self.save_file(platform, request);
    }

    /// Exports the adopted system's law as controller code; the header carries this
    /// session's certificate verdict when there is one for it.
    pub fn export_controller(
        &mut self,
        platform: &dyn Platform,
        lang: crate::core::design::codegen::Lang,
    ) {
        use crate::core::design::codegen;
        let Some(sys) = self.model.system.clone() else {
            return;
        };
        let verdict = match &self.model.design.certificate {
            Some(c) => codegen::certificate_note(c),
            None => "certificate: not run for this law (Certify in the design assistant, or the CLI's export)".into(),
        };
        let opts = codegen::ControllerOptions {
            notes: codegen::dated_notes(verdict),
            regularized_eps: self.controller_eps,
            ..codegen::ControllerOptions::default()
        };
        match codegen::controller(&sys.scenario, lang, &opts) {
            Ok(code) => {
                let name = format!("{}-controller.{}", self.scenario_stem(), lang.extension());
                self.save_file(
                    platform,
                    SaveRequest::new(name, "text/plain;charset=utf-8", code.into_bytes()),
                );
            }
            Err(e) => self.model.status = format!("cannot export the controller: {e}"),
        }
    }

    /// Exports the design report (HTML with embedded figures) for the adopted system.
    pub fn export_report(&mut self, platform: &dyn Platform) {
        // Short budgets: the report runs in the frame (the browser has no threads).
        let budget = report::ReportBudget {
            certify_secs: 1.0,
            margin_boxes: 1500,
        };
        match report::html(self, budget) {
            Ok(html) => {
                let name = format!("{}-report.html", self.scenario_stem());
                self.save_file(
                    platform,
                    SaveRequest::new(name, "text/html;charset=utf-8", html.into_bytes()),
                );
            }
            Err(e) => self.model.status = format!("no report yet: {e}"),
        }
    }

    /// The scenario's name as a file-name stem.
    fn scenario_stem(&self) -> String {
        sanitize(
            &self
                .model
                .system
                .as_ref()
                .map_or("scenario".to_string(), |s| s.scenario.name.clone()),
        )
    }

    /// Hands a file to the platform and says what happened.
    fn save_file(&mut self, platform: &dyn Platform, request: SaveRequest) {
        self.model.status = match platform.save_file(request) {
            Ok(what) => what,
            Err(e) => format!("not saved: {e}"),
        };
    }

    fn menu_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        ui.horizontal(|ui| {
            ui.menu_button("Presets", |ui| {
                for (stem, text) in crate::core::model::reference::SHIPPED {
                    if let Ok(sc) = Scenario::from_toml(text)
                        && ui.button(format!("{} ({stem})", sc.name)).clicked()
                    {
                        self.load(&sc);
                        ui.close();
                    }
                }
            });
            if ui.button("Open…").clicked() && !platform.pick_scenario() {
                self.model.status = "type a path in the field and press Open".into();
            }
            if ui
                .add(
                    egui::TextEdit::singleline(&mut self.open_path)
                        .desired_width(140.0)
                        .hint_text("scenario.toml"),
                )
                .lost_focus()
                && ui.input(|i| i.key_pressed(egui::Key::Enter))
                || ui
                    .small_button("Open")
                    .on_hover_text("open the scenario file at this path")
                    .clicked()
            {
                match platform.read_scenario(&self.open_path) {
                    Ok(text) => {
                        let name = self.open_path.trim().to_string();
                        self.open_text(&name, &text);
                        if self.model.status.starts_with("opened") {
                            self.scenario_path = Some(name);
                        }
                    }
                    Err(e) => self.model.status = e,
                }
            }
            if ui.button("Save scenario").on_hover_text("Ctrl+S").clicked() {
                self.save(platform, false);
            }
            if ui.button("Save as…").clicked() {
                self.save(platform, true);
            }
            ui.menu_button("Export", |ui| {
                ui.label("the current view as a figure (no controls), named after the scenario");
                if ui.button("PNG (Ctrl+E)").clicked() {
                    self.export(platform, FigureFormat::Png);
                    ui.close();
                }
                if ui.button("SVG (Ctrl+Shift+E)").clicked() {
                    self.export(platform, FigureFormat::Svg);
                    ui.close();
                }
                ui.separator();
                if ui
                    .button("design report (HTML)")
                    .on_hover_text("one self-contained file: system, conditions, certificate, figures, margins, code")
                    .clicked()
                {
                    self.export_report(platform);
                    ui.close();
                }
                ui.separator();
                ui.label("the switched law u(x) as a self-contained controller");
                let mut regularised = self.controller_eps.is_some();
                ui.horizontal(|ui| {
                    ui.checkbox(&mut regularised, "regularised, ε =");
                    let mut eps = self.controller_eps.unwrap_or(0.1);
                    ui.add_enabled(
                        regularised,
                        egui::DragValue::new(&mut eps).speed(0.01).range(1e-9..=1e9),
                    );
                    self.controller_eps = regularised.then_some(eps);
                });
                for lang in crate::core::design::codegen::Lang::ALL {
                    let label = match lang {
                        crate::core::design::codegen::Lang::C => "controller in C99",
                        crate::core::design::codegen::Lang::Python => "controller in Python",
                        crate::core::design::codegen::Lang::Rust => "controller in Rust",
                    };
                    if ui.button(label).clicked() {
                        self.export_controller(platform, lang);
                        ui.close();
                    }
                }
            });
            let can_undo = self.model.history.can_undo(&self.editor);
            if ui
                .add_enabled(can_undo, egui::Button::new("Undo"))
                .on_hover_text("Ctrl+Z")
                .clicked()
            {
                self.undo();
            }
            if ui
                .add_enabled(self.model.history.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Ctrl+Shift+Z")
                .clicked()
            {
                self.redo();
            }
            if ui.button("Share link").clicked() {
                self.share(platform);
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                theme_ui(ui);
                ui.label(egui::RichText::new("contraction-lab").strong());
            });
        });
    }

    fn shortcuts_ui(&mut self, ui: &mut egui::Ui, platform: &dyn Platform) {
        let (redo, undo) = ui.input_mut(|i| {
            (
                i.consume_key(
                    egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                    egui::Key::Z,
                ),
                i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z),
            )
        });
        if undo {
            self.undo();
        }
        if redo {
            self.redo();
        }
        let (svg, save, export, k1, k2, k3, k4, synth, cert) = ui.input_mut(|i| {
            (
                i.consume_key(
                    egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                    egui::Key::E,
                ),
                i.consume_key(egui::Modifiers::COMMAND, egui::Key::S),
                i.consume_key(egui::Modifiers::COMMAND, egui::Key::E),
                i.consume_key(egui::Modifiers::ALT, egui::Key::Num1),
                i.consume_key(egui::Modifiers::ALT, egui::Key::Num2),
                i.consume_key(egui::Modifiers::ALT, egui::Key::Num3),
                i.consume_key(egui::Modifiers::ALT, egui::Key::Num4),
                i.consume_key(egui::Modifiers::ALT, egui::Key::S),
                i.consume_key(egui::Modifiers::ALT, egui::Key::C),
            )
        });
        if synth && self.model.design.synthesis_rx.is_none() {
            self.design_action(design::DesignAction::Synthesize, platform);
        }
        if cert && self.model.design.certifier.is_none() {
            self.design_action(design::DesignAction::Certify, platform);
        }
        if save {
            self.save(platform, false);
        }
        if export {
            self.export(platform, FigureFormat::Png);
        }
        if svg {
            self.export(platform, FigureFormat::Svg);
        }
        if k1 {
            self.tab = Tab::Heatmap;
        }
        if k2 {
            self.tab = Tab::Phase;
        }
        if k3 {
            self.tab = Tab::Decay;
        }
        if k4 {
            self.tab = Tab::Time;
        }
    }

    /// Goes back one edit (an edit still waiting to be adopted first).
    pub fn undo(&mut self) {
        match self.model.history.undo(&self.editor) {
            Some(ed) => self.restore_editor(ed, "undone"),
            None => self.model.status = "nothing to undo".into(),
        }
    }

    /// Goes forward one undone edit.
    pub fn redo(&mut self) {
        match self.model.history.redo() {
            Some(ed) => self.restore_editor(ed, "redone"),
            None => self.model.status = "nothing to redo".into(),
        }
    }

    fn restore_editor(&mut self, ed: editor::SystemEditor, what: &str) {
        self.editor = ed;
        self.model.edit_since = None;
        self.rebuild();
        self.model.status = format!("{what}: {}", self.editor.name);
    }

    /// Loads a scenario into the editor and the views.
    pub fn load(&mut self, sc: &Scenario) {
        self.editor = editor::SystemEditor::from_scenario(sc);
        self.model.requested = None;
        self.model.pairs = pairs::Pairs::default();
        self.scenario_path = None;
        self.model.design.clear_results();
        self.heatmap = heatmap::HeatmapView::default();
        self.pair_t_end = sc.pairs.first().map_or(5.0, |p| p.t_end);
        // Compiles it, requests its analysis and simulates its first pair.
        self.rebuild();
    }

    /// Opens scenario text (from a file or an upload); errors go to the status line.
    pub fn open_text(&mut self, name: &str, text: &str) {
        match Scenario::from_toml(text).and_then(|sc| System::new(&sc).map(|_| sc)) {
            Ok(sc) => {
                self.load(&sc);
                self.model.status = format!("opened {name}");
            }
            Err(e) => self.model.status = format!("could not open {name}: {e}"),
        }
    }

    /// Saves the scenario: back to the file it came from (Ctrl+S), else (or with `choose`)
    /// through the save dialog or a download.
    fn save(&mut self, platform: &dyn Platform, choose: bool) {
        match self.editor.to_scenario() {
            Ok(sc) => {
                let mut request = SaveRequest::new(
                    format!("{}.toml", sanitize(&sc.name)),
                    "text/plain;charset=utf-8",
                    sc.to_toml().into_bytes(),
                );
                if !choose {
                    request.path = self.scenario_path.clone();
                }
                self.save_file(platform, request);
            }
            Err(e) => self.model.status = format!("cannot save: {e}"),
        }
    }

    fn share(&mut self, platform: &dyn Platform) {
        if let Ok(sc) = self.editor.to_scenario() {
            self.model.status = match platform.share(&sc.to_toml()) {
                Some(link) => format!("link: {link}"),
                None => "sharing links exist in the web build".into(),
            };
        }
    }
}

/// A number as the shortest decimal that reads back as the same float (`0.3`, `-10`,
/// `1e-7`): for values that came from the user or from exact arithmetic.
pub fn number(v: f64) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf" } else { "-inf" }.into();
    }
    let v = v + 0.0;
    let mut buf = ryu::Buffer::new();
    let s = buf.format_finite(v);
    s.strip_suffix(".0").unwrap_or(s).to_string()
}

/// A measured number to four significant digits (`0.3127`, `-12.5`, `1.25e-7`), for
/// readouts and plot labels.
pub fn number_short(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return number(v);
    }
    let mag = v.abs().log10().floor() as i32;
    if (-4..=6).contains(&mag) {
        let decimals = (3 - mag).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" { "0".into() } else { s }
    } else {
        let s = format!("{v:.3e}");
        // 1.250e-7 → 1.25e-7
        match s.split_once('e') {
            Some((m, e)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{e}")
            }
            None => s,
        }
    }
}

/// Replaces characters the default egui font cannot draw (superscript ±, combining marks,
/// some arrows) with plain equivalents, for text that comes from the core or from files.
pub fn plain(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '⁺' => out.push('+'),
            '⁻' => out.push('-'),
            '\u{0304}' | '\u{0305}' => out.push_str("_bar"),
            '→' => out.push_str("->"),
            '∇' => out.push_str("grad "),
            'ᵀ' => out.push_str("^T"),
            '✔' | '✓' => out.push_str("ok"),
            '✘' | '✗' => out.push('x'),
            c if (c as u32) >= 0x1F000 => {}
            c => out.push(c),
        }
    }
    out
}

/// Theme switch (System follows the OS), with labels the default font can draw.
fn theme_ui(ui: &mut egui::Ui) {
    let mut pref = ui.ctx().options(|o| o.theme_preference);
    let before = pref;
    ui.selectable_value(&mut pref, egui::ThemePreference::Dark, "Dark");
    ui.selectable_value(&mut pref, egui::ThemePreference::Light, "Light");
    ui.selectable_value(&mut pref, egui::ThemePreference::System, "System");
    ui.label("theme:");
    if pref != before {
        ui.ctx().set_theme(pref);
    }
}

fn close(a: [f64; 2], b: [f64; 2]) -> bool {
    let w = (a[1] - a[0]).abs().max(1e-300);
    (a[0] - b[0]).abs() < 1e-3 * w && (a[1] - b[1]).abs() < 1e-3 * w
}

fn sanitize(name: &str) -> String {
    let mut s = String::with_capacity(name.len());
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('_') {
            s.push('_');
        }
    }
    let s = s.trim_matches('_').to_string();
    if s.is_empty() { "scenario".into() } else { s }
}

/// Encodes a scenario for a URL fragment (percent-encoding of the TOML text).
pub fn encode_scenario(toml: &str) -> String {
    let mut out = String::with_capacity(toml.len() * 2);
    for b in toml.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Decodes [`encode_scenario`]; None when malformed.
pub fn decode_scenario(s: &str) -> Option<String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(if bytes[i] == b'+' { b' ' } else { bytes[i] });
            i += 1;
        }
    }
    String::from_utf8(out).ok()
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

    #[test]
    fn without_threads_the_analysis_advances_over_frames() {
        let mut pg = Playground::default();
        assert!(pg.model.analysis.is_none());
        let mut frames = 0;
        while pg.model.analysis.is_none() && frames < 10_000 {
            pg.poll(&NoPlatform);
            frames += 1;
        }
        assert!(frames > 1, "the job was split over frames");
        assert!(
            pg.model
                .analysis
                .as_ref()
                .is_some_and(|a| a.conditions.holds)
        );
        assert!(!pg.busy());
    }

    #[test]
    fn scenario_url_encoding_round_trips() {
        let text = crate::core::model::reference::SHIPPED[0].1;
        assert_eq!(
            decode_scenario(&encode_scenario(text)).as_deref(),
            Some(text)
        );
    }
}
