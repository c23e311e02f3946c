//! What the user asks for, carried out on the playground: trajectory pairs, the design
//! assistant (synthesis, certificate, boxes, margins), files (open, save, share, export)
//! and undo/redo; and what the views return each frame, applied.

use std::sync::Arc;

use super::{FigureFormat, Playground};
use crate::core::design::metric::MetricSearch;
use crate::core::design::synthesis::{Basis, Synthesis, SynthesisOptions};
use crate::core::model::scenario::Scenario;
use crate::core::model::system::System;
use crate::core::verify::certify::{Certificate, CertifyOptions, Verdict};
use crate::core::verify::invariance::BoxGrower;
use crate::jobs::Background;
use crate::jobs::certificate::CertifyJob;
use crate::jobs::largest_box::GrowJob;
use crate::jobs::pairs::{Direction, simulate_pair_in};
use crate::jobs::synthesis::{MetricJob, SynthesisJob};
use crate::ui::text::sanitize;
use crate::ui::views::design::DesignAction;
use crate::ui::views::{editor, heatmap, pairs};
use crate::ui::{Platform, SaveRequest, number, report};

impl Playground {
    /// What the heatmap asked for this frame, kept for the next poll.
    pub(super) fn heatmap_wants(&mut self, wants: heatmap::HeatmapAction) {
        let heatmap::HeatmapAction { window, projection } = wants;
        if window.is_some() {
            self.model.want_window = window;
        }
        if projection.is_some() {
            self.model.want_projection = projection;
        }
    }

    /// Re-simulates every kept pair for a new system (the scenario's own pairs when the
    /// number of states changed).
    pub(super) fn rerun_pair(&mut self, sys: &Arc<System>) {
        self.model.pairs.rerun(sys, self.editor.t_end.max(1e-3));
    }

    /// Simulates a pair from x0 and y0 (forward in time) and keeps it beside the others.
    pub fn launch_pair(&mut self, x0: &[f64], y0: &[f64]) {
        self.add_pair(x0, y0, false);
    }

    /// Replaces every kept pair by one from x0 and y0 (the headless renderer's pair).
    pub fn keep_only_pair(&mut self, x0: &[f64], y0: &[f64]) {
        self.model.pairs = crate::jobs::pairs::Pairs::default();
        self.add_pair(x0, y0, false);
    }

    pub(super) fn add_pair(&mut self, x0: &[f64], y0: &[f64], backward: bool) {
        let direction = if backward {
            Direction::Backward
        } else {
            Direction::Forward
        };
        self.add_pair_in(x0, y0, direction);
    }

    /// Keeps the pair a click in the phase portrait launched: simulated the way the phase
    /// view's "click launches" setting says (forward and backward by default).
    pub(super) fn add_clicked_pair(&mut self, x0: &[f64], y0: &[f64]) {
        self.add_pair_in(x0, y0, self.phase.launch);
    }

    fn add_pair_in(&mut self, x0: &[f64], y0: &[f64], direction: Direction) {
        let Some(sys) = &self.model.system else {
            return;
        };
        if x0.len() != sys.n || y0.len() != sys.n {
            self.model.status = format!("a pair needs {} coordinates each", sys.n);
            return;
        }
        let r = simulate_pair_in(sys, [x0, y0], self.editor.t_end.max(1e-3), direction);
        self.model.status = format!(
            "pair from x₀ = ({}){}: {}",
            x0.iter().map(|v| number(*v)).collect::<Vec<_>>().join(", "),
            match direction {
                Direction::Forward => String::new(),
                d => format!(", {}", d.label()),
            },
            r.x.termination.message
        );
        if self.model.pairs.add(r) {
            self.model.status.push_str(&format!(
                " (at most {} pairs are kept: the oldest was dropped)",
                crate::jobs::pairs::Pairs::MAX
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
                let csv = crate::ui::csv::trajectory_csv(&p.result);
                self.save_file(
                    platform,
                    SaveRequest::new(name, "text/csv", csv.into_bytes()),
                );
            }
        }
    }

    /// Stops the certifier and shows what it has proved so far.
    pub(super) fn finish_certificate(&mut self) {
        if let Some(cert) = self
            .model
            .design
            .certifier
            .take()
            .and_then(Background::stop)
        {
            self.certificate_done(cert);
        }
    }

    pub(super) fn certificate_done(&mut self, cert: Certificate) {
        self.model.status = format!(
            "certificate: {} ({} certified, {} undecided boxes)",
            cert.verdict.as_str(),
            cert.certified,
            cert.undecided
        );
        self.model.design.certificate = Some(Arc::new(cert));
        self.model.design.generation += 1;
    }

    /// Runs what the design panel asked for.
    pub fn design_action(&mut self, action: DesignAction, platform: &dyn Platform) {
        match action {
            DesignAction::Stop => self.finish_certificate(),
            DesignAction::Margin => self.measure_margin(),
            DesignAction::Weights => {
                self.model.design.weights = self.model.system.as_ref().map(|sys| {
                    crate::core::design::weights::search_weights(sys, 61).map_err(|e| e.to_string())
                });
            }
            DesignAction::ApplyWeights => self.apply_weights(),
            DesignAction::Metric => self.start_metric(platform),
            DesignAction::ApplyMetric => self.apply_metric(),
            DesignAction::GrowBox => self.start_box_search(),
            DesignAction::Certify => self.start_certificate(platform),
            DesignAction::Synthesize => self.start_synthesis(platform),
        }
    }

    /// The measurement margin for the rate the certificate proved (half of c̄ without one).
    fn measure_margin(&mut self) {
        let required = match &self.model.design.certificate {
            Some(c) if c.verdict == Verdict::Certified => c.rate,
            _ => 0.5 * self.editor.c_bar,
        };
        self.model.design.margin = self.model.system.as_ref().map(|sys| {
            use crate::core::verify::robust::{MARGIN_BOXES, measurement_margin};
            measurement_margin(sys, required, MARGIN_BOXES).map_err(|e| e.to_string())
        });
    }

    /// Puts the weights found into the editor (a new system).
    fn apply_weights(&mut self) {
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

    /// Starts the metric search for the system in the editor, on a worker.
    fn start_metric(&mut self, platform: &dyn Platform) {
        match self.editor.to_scenario() {
            Ok(sc) => {
                let tag = self.model.system_generation;
                let job = MetricJob::metric(sc, 41);
                self.model.design.metric_job = Some(Background::spawn_remote(job, tag, platform));
                self.model.design.metric = None;
            }
            Err(e) => self.model.design.metric = Some(Err(format!("fix the system first: {e}"))),
        }
    }

    /// Applies a finished metric search started for system generation `started_for`.
    pub(super) fn metric_done(&mut self, r: Result<MetricSearch, String>, started_for: u64) {
        if started_for != self.model.system_generation {
            self.model.status =
                "a metric search finished for a system that has changed since; it was discarded"
                    .into();
            return;
        }
        self.model.design.metric = Some(r);
    }

    /// Puts the metric found into the norm (the 2-norm with P).
    fn apply_metric(&mut self) {
        if let Some(Ok(m)) = &self.model.design.metric {
            self.editor.norm = crate::core::model::measure::NormKind::Two;
            self.editor.weighting = editor::Weighting::Metric;
            self.editor.metric = crate::ui::views::design::metric_text(&m.p);
            self.rebuild();
        }
    }

    /// The point the box search grows around: the typed one, or the centre of C_d.
    fn box_centre(&self, sys: &System) -> Result<Vec<f64>, String> {
        if self.design.around.trim().is_empty() {
            return Ok(sys
                .scenario
                .region_box()
                .iter()
                .map(|r| 0.5 * (r[0] + r[1]))
                .collect());
        }
        let parsed: Result<Vec<f64>, _> = self
            .design
            .around
            .split(',')
            .map(|p| p.trim().parse::<f64>())
            .collect();
        match parsed {
            Ok(v) if v.len() == sys.n && v.iter().all(|x| x.is_finite()) => Ok(v),
            _ => Err(format!(
                "type {} comma-separated numbers (one per state)",
                sys.n
            )),
        }
    }

    /// Starts the largest-certified-box search, a slice per frame.
    fn start_box_search(&mut self) {
        let Some(sys) = self.model.system.clone() else {
            return;
        };
        let centre = match self.box_centre(&sys) {
            Ok(c) => c,
            Err(e) => {
                self.model.design.largest = Some(Err(e));
                return;
            }
        };
        let opts = CertifyOptions {
            delta: self.design.delta,
            max_depth: self.design.max_depth.min(30),
            time_limit_secs: 1.0,
            ..Default::default()
        };
        match BoxGrower::new(sys, &centre, 4.0, opts) {
            Ok(g) => {
                let tag = self.model.system_generation;
                self.model.design.grower = Some(Background::in_frames(GrowJob::new(g), tag));
                self.model.design.largest = None;
            }
            Err(e) => self.model.design.largest = Some(Err(e.to_string())),
        }
    }

    /// Starts the synthesis of u⁺ on a worker (in this frame where there are no threads).
    fn start_synthesis(&mut self, platform: &dyn Platform) {
        let sc = match self.editor.to_scenario() {
            Ok(sc) => sc,
            Err(e) => {
                self.model.design.synthesis = Some(Err(format!("fix the system first: {e}")));
                return;
            }
        };
        let basis = match self.design.basis.parse::<Basis>() {
            Ok(b) => b,
            Err(e) => {
                self.model.design.synthesis = Some(Err(format!("basis: {e}")));
                return;
            }
        };
        let opts = SynthesisOptions {
            basis,
            objective: self.design.objective,
            // Refined on the certificate's counterexamples as the CLI's `synthesize` is (a
            // budget in boxes: the same law on every platform); the playground then
            // certifies the law with the design panel's settings and draws the boxes.
            ..Default::default()
        };
        let tag = self.model.system_generation;
        let job = SynthesisJob::synthesis(sc, opts);
        self.model.design.synthesis_job = Some(Background::spawn_remote(job, tag, platform));
        // A synchronous platform has already answered, and without threads or workers the
        // LP runs in this frame; a thread or a worker answers later.
        self.poll_design(platform, crate::jobs::FRAME_BUDGET_SECS);
    }

    /// Applies a finished synthesis started for system generation `started_for`.
    pub(super) fn synthesis_done(
        &mut self,
        r: Result<Synthesis, String>,
        started_for: u64,
        platform: &dyn Platform,
    ) {
        if started_for != self.model.system_generation {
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
                // Recompiles, re-analyses and re-runs the pair with the new law; the
                // certificate follows the new map (see `poll_design`).
                self.rebuild();
                self.model.status = format!("synthesized u+ = {}", s.u_plus.join(", "));
                self.model.design.certify_when_analysed = Some(self.model.system_generation);
            }
            Err(e) => self.model.status = format!("synthesis failed: {e}"),
        }
        self.model.design.synthesis = Some(r);
    }

    /// Starts the certifier over C_d: on a web worker where the platform has them (at full
    /// speed, however slowly the page draws), else a slice per frame (Stop keeps what it
    /// proved).
    pub(super) fn start_certificate(&mut self, platform: &dyn Platform) {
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
        match CertifyJob::new(&sys, opts) {
            Ok(job) => {
                let tag = self.model.system_generation;
                let bg = if platform.workers() > 0 {
                    Background::spawn_remote(job, tag, platform)
                } else {
                    Background::in_frames(job, tag)
                };
                self.model.design.certifier = Some(bg);
                self.model.design.certificate = None;
                self.model.design.generation += 1;
            }
            Err(e) => self.model.status = format!("cannot certify: {e}"),
        }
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
        match codegen::controller_for(&sys, lang, &opts) {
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
            margin_boxes: crate::core::verify::robust::MARGIN_BOXES,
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
    pub(super) fn scenario_stem(&self) -> String {
        sanitize(
            &self
                .model
                .system
                .as_ref()
                .map_or("scenario".to_string(), |s| s.scenario.name.clone()),
        )
    }

    /// Hands a file to the platform and says what happened.
    pub(super) fn save_file(&mut self, platform: &dyn Platform, mut request: SaveRequest) {
        let typed = self.open_path.trim();
        if !typed.is_empty() {
            request.folder = Some(typed.to_string());
        }
        self.model.status = match platform.save_file(request) {
            Ok(what) => what,
            Err(e) => format!("not saved: {e}"),
        };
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

    pub(super) fn restore_editor(&mut self, ed: editor::SystemEditor, what: &str) {
        self.editor = ed;
        self.model.edit.stop_waiting();
        self.rebuild();
        self.model.status = format!("{what}: {}", self.editor.name);
    }

    /// Loads a scenario into the editor and the views.
    pub fn load(&mut self, sc: &Scenario) {
        self.editor = editor::SystemEditor::from_scenario(sc);
        // An edit still waiting for its pause is replaced, not adopted after it.
        self.model.edit.stop_waiting();
        self.model.requested = None;
        self.model.pairs = crate::jobs::pairs::Pairs::default();
        self.scenario_path = None;
        self.model.design.clear_results();
        self.heatmap = heatmap::HeatmapView::default();
        // Compiles it, requests its analysis and simulates its first pair.
        self.rebuild();
    }

    /// Opens scenario text (from a file or an upload); errors go to the status line.
    pub fn open_text(&mut self, name: &str, text: &str) {
        if let Some(why) = crate::core::model::link::damaged(text) {
            self.model.status = format!("could not open {name}: {why}");
            return;
        }
        match Scenario::from_toml(text).and_then(|sc| System::new(&sc).map(|_| sc)) {
            Ok(sc) => {
                self.load(&sc);
                self.model.status = format!("opened {name}");
            }
            Err(e) => self.model.status = format!("could not open {name}: {e}"),
        }
    }

    /// Saves the scenario: back to the file it came from (Ctrl+S), else (or with
    /// [`SaveTo::Choose`]) through the save dialog or a download, or to the typed path (a
    /// file, or a folder to save into).
    pub(super) fn save(&mut self, platform: &dyn Platform, to: SaveTo) {
        let choose = to;
        match self.editor.to_scenario() {
            Ok(sc) => {
                let mut request = SaveRequest::new(
                    format!("{}.toml", sanitize(&sc.name)),
                    "text/plain;charset=utf-8",
                    sc.to_toml().into_bytes(),
                );
                match choose {
                    SaveTo::TheFile => request.path = self.scenario_path.clone(),
                    SaveTo::Choose => {}
                    SaveTo::TypedPath => request.path = Some(self.open_path.trim().to_string()),
                }
                self.save_file(platform, request);
            }
            Err(e) => self.model.status = format!("cannot save: {e}"),
        }
    }

    pub(super) fn share(&mut self, platform: &dyn Platform) {
        if let Ok(sc) = self.editor.to_scenario() {
            self.model.status = match platform.share(&sc.to_toml()) {
                Some(link) => format!("link: {link}"),
                None => "sharing links exist in the web build".into(),
            };
        }
    }
}

/// Where Save writes the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SaveTo {
    /// Back to the file it was opened from (else as [`SaveTo::Choose`]).
    TheFile,
    /// Wherever the user chooses (the dialog, a download).
    Choose,
    /// The path typed beside Open: a file, or a folder to save into.
    TypedPath,
}
