//! The per-frame loop: [`Playground::poll`] advances the background work (the edit's
//! analysis asked ahead, the window's analysis, the conditions check, the projection, the
//! design assistant's jobs) within one frame budget on this thread, and starts what is due.

use std::sync::Arc;

use super::Playground;
use super::model::{Model, close, same_window};
use crate::core::analysis::Slice;
use crate::jobs::analysis::AnalysisJob;
use crate::jobs::conditions::ConditionsJob;
use crate::jobs::projection::ProjectionJob;
use crate::jobs::{Background, FRAME_BUDGET_SECS, poll_slot};
use crate::ui::Platform;

/// The frame time (s) the background work may take together on the UI thread (web): the
/// analysis first, then the conditions check and the design assistant's jobs with what is
/// left (nothing, in the frame that read a large answer from a worker).
const IN_FRAME_SHARE_SECS: f64 = 0.012;

/// Points per axis of the first map where workers compute it (see `start_analysis`).
pub(super) const FIRST_MAP_POINTS: usize = 192;

impl Playground {
    pub(super) fn request(&mut self, slice: Slice, nx: usize, ny: usize) {
        self.model.requested = Some((slice, nx, ny));
        self.model.analysis_due = true;
    }

    /// Starts or advances background work; call once per frame. Work done on this thread
    /// (the web's) shares one frame budget: the analysis of the window first, then the
    /// conditions check with what is left.
    pub fn poll(&mut self, platform: &dyn Platform) {
        let frame = web_time::Instant::now();
        self.model.edit.poll_ahead();
        self.adopt_wanted_window();
        self.poll_analysis(FRAME_BUDGET_SECS);
        if self.model.analysis_due && self.model.analysis_job.is_none() {
            self.start_analysis(platform);
        }
        let left = || (IN_FRAME_SHARE_SECS - frame.elapsed().as_secs_f64()).max(0.0);
        self.poll_conditions(platform, left());
        self.poll_projection(platform, left());
        self.poll_design(platform, left());
        self.poll_sweep(platform, left());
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
        self.model.analysis_due = false;
        // With workers (the web), the very first map is coarse: it is on screen sooner and
        // the frame that draws it is cheap; the heatmap then asks for its own resolution.
        // (Not after an edit: the latency of an edit is not the map's size.)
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

    /// Whether background work is in flight (the UI shows a spinner and keeps repainting).
    pub fn busy(&self) -> bool {
        self.model.analysis_job.is_some()
            || self.model.projection_job.is_some()
            || self.model.conditions_job.is_some()
            || self.model.analysis_due
            || self.model.design.busy()
            || self.sweeping()
    }

    /// Whether all work in flight is on workers: no analysis to start, no design job, and
    /// every analysis, conditions and projection job waiting for a worker's reply.
    pub fn waiting_on_workers_only(&self) -> bool {
        fn remote<J: crate::jobs::Job>(bg: &Option<Background<J>>) -> bool {
            bg.as_ref().is_none_or(Background::on_workers)
        }
        let m = &self.model;
        !m.analysis_due
            && !m.design.busy()
            && remote(&m.analysis_job)
            && remote(&m.conditions_job)
            && remote(&m.projection_job)
            && m.sweep_jobs.iter().all(remote)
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
