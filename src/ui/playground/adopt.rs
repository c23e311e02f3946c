//! Where a pending edit is adopted: [`Playground::rebuild`] re-reads the editor, and on
//! success the new system replaces the old one (a new generation, every result tagged
//! with it), taking over the analysis asked ahead for it; the typing pause that triggers
//! it; a new c̄, applied without recompiling.

use std::sync::Arc;

use super::pending::{Ahead, Prefetch, Ripe};
use super::{EDIT_ERROR, Playground};
use crate::core::analysis::Slice;
use crate::core::model::scenario::ScenarioError;
use crate::core::model::system::System;
use crate::jobs::analysis::Plane;
use crate::ui::views::editor;

impl Playground {
    /// An edit is adopted after a pause in typing (or on Enter), so that half-typed input
    /// never becomes the system; a held slider's waits for its release (see
    /// [`PendingEdit::ripe`](super::PendingEdit::ripe)).
    pub(super) fn adopt_edit_after_pause(&mut self, ui: &egui::Ui, now: f64) {
        let enter = ui.input(|i| i.key_pressed(egui::Key::Enter));
        let pointer_down = ui.input(|i| i.pointer.any_down());
        match self.model.edit.ripe(now, enter, pointer_down) {
            Ripe::Adopt => {
                self.model.edit.stop_waiting();
                self.rebuild();
            }
            Ripe::In(secs) => ui
                .ctx()
                .request_repaint_after(std::time::Duration::from_secs_f64(secs)),
            // Held: the release is an event, so it brings the frame that adopts the edit.
            Ripe::Held | Ripe::Nothing => {}
        }
    }

    /// Re-reads the editor: on success the new system replaces the old one and analysis is
    /// requested; on failure the error stays on the field and the old views stay.
    pub fn rebuild(&mut self) {
        // The edit is adopted (or refused): its preview goes, and what was asked ahead is
        // taken whatever follows: it is of this edit or of none.
        let prefetch = self.model.edit.adopted();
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

    /// The adopted edit's analysis is the one asked for while it waited: answered, the
    /// views of this frame draw it; still on the workers, it is the running analysis.
    fn take_over(&mut self, prefetched: Prefetch) {
        self.model.analysis_due = false;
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
