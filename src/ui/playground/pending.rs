//! The edit that waits to be adopted ([`PendingEdit`]): the editor changed, and the
//! change becomes the system after a pause in typing (or on Enter, or on the release of a
//! held slider; see `adopt.rs`). Meanwhile the host's GPU previews its heatmap, or the web's
//! workers compute its analysis ahead ([`Prefetch`]), which the adoption takes over.

use std::sync::Arc;

use super::{Playground, Preview};
use crate::core::analysis::Slice;
use crate::core::model::system::System;
use crate::jobs::analysis::{Analysis, AnalysisJob};
use crate::jobs::{Background, FRAME_BUDGET_SECS, Poll};
use crate::ui::{GpuHeatmapRequest, Platform};

/// How long the editor waits after the last keystroke before the edit becomes the system.
pub const EDIT_PAUSE_SECS: f64 = 0.35;

/// An edit waiting for the typing pause: when it was made, whether its preview is due,
/// the preview and the analysis asked ahead. One value, so that what waits, what is
/// previewed and what is taken over at the adoption cannot drift apart.
#[derive(Default)]
pub struct PendingEdit {
    /// When the editor was last changed, while that edit waits to be adopted.
    pub(super) since: Option<f64>,
    /// Whether the edit changed since its preview was drawn.
    pub(super) preview_due: bool,
    /// The heatmap of the edit drawn by the host's GPU (see `Platform::gpu_heatmap`),
    /// shown until the edit is adopted.
    pub preview: Option<Preview>,
    /// The analysis of the edit, asked of the workers while it waits (see
    /// `Playground::prefetch_analysis`).
    pub(super) prefetch: Option<Prefetch>,
}

/// What the frame does with a waiting edit (see [`PendingEdit::ripe`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Ripe {
    /// Nothing waits.
    Nothing,
    /// Adopt it now.
    Adopt,
    /// Ask for a frame this many seconds from now, when the pause is over.
    In(f64),
    /// A previewed slider is held: its release is an event, and brings the adopting frame.
    Held,
}

impl PendingEdit {
    /// The editor changed the system at `now`: it waits for the pause, and its preview is due.
    pub(super) fn edited(&mut self, now: f64) {
        self.since = Some(now);
        self.preview_due = true;
    }

    /// Only the final time changed at `now` (the pairs panel): adopted after the pause like
    /// an edit, with nothing new to preview.
    pub(super) fn retimed(&mut self, now: f64) {
        self.since = Some(now);
    }

    /// Nothing waits any more: the edit is adopted now, or replaced (a loaded scenario, an
    /// undo).
    pub(super) fn stop_waiting(&mut self) {
        self.since = None;
    }

    /// Whether the waiting edit changed since its preview was drawn; cleared by asking.
    pub(super) fn take_preview_due(&mut self) -> bool {
        if self.since.is_none() || !self.preview_due {
            return false;
        }
        self.preview_due = false;
        true
    }

    /// The edit is adopted or refused: its preview goes, and what was asked ahead for it is
    /// handed to the adoption (which keeps it only if it is for the adopted system).
    pub(super) fn adopted(&mut self) -> Option<Prefetch> {
        self.preview = None;
        self.preview_due = false;
        self.prefetch.take()
    }

    /// At `now`, with Enter pressed or not and the pointer down or not: adopt, wait for the
    /// pause, or wait for a held slider's release. While the GPU previews the edit and the
    /// pointer is held, it waits for the release: the preview follows the drag, and the
    /// analysis of every value the slider rests on would be work thrown away.
    pub(super) fn ripe(&self, now: f64, enter: bool, pointer_down: bool) -> Ripe {
        let Some(since) = self.since else {
            return Ripe::Nothing;
        };
        let held = self.preview.is_some() && pointer_down;
        if enter || (now - since >= EDIT_PAUSE_SECS && !held) {
            Ripe::Adopt
        } else if held {
            Ripe::Held
        } else {
            Ripe::In((EDIT_PAUSE_SECS - (now - since)).max(0.0))
        }
    }

    /// Takes the workers' answer for the edit if it is in; gives the look-ahead up if they
    /// failed.
    pub(super) fn poll_ahead(&mut self) {
        if let Some(prefetch) = &mut self.prefetch
            && !prefetch.poll()
        {
            self.prefetch = None;
        }
    }
}

/// The analysis of an edit that waits to be adopted, already asked of the web's workers:
/// the adoption after the typing pause takes it over instead of asking afresh, so that the
/// edit's heatmap is on screen in the frame that adopts it rather than after the answer's
/// trip past the frame the page paints meanwhile.
pub(super) struct Prefetch {
    /// The edit, compiled: it becomes the system if its scenario is the one adopted.
    pub(super) system: Arc<System>,
    /// The window and resolution the analysis is for.
    pub(super) window: (Slice, usize, usize),
    /// Where its analysis is.
    pub(super) analysis: Ahead,
}

/// Where a [`Prefetch`]'s analysis is.
pub(super) enum Ahead {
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

impl Playground {
    /// While an edit waits to be adopted, the workers compute its analysis (where there
    /// are workers and the pointer is up: a typed edit), which the adoption then takes
    /// over; otherwise the host's GPU draws its heatmap (where it has one), so that a
    /// dragged slider moves the map at once. An edit that does not compile, or a host
    /// with neither, shows the last map. `held`: the pointer is down.
    pub(super) fn preview_edit(&mut self, platform: &dyn Platform, held: bool) {
        if !self.model.edit.take_preview_due() {
            return;
        }
        let Some(sys) = self
            .editor
            .to_scenario()
            .ok()
            .and_then(|sc| System::new(&sc).ok())
        else {
            self.model.edit.preview = None;
            self.model.edit.prefetch = None;
            return;
        };
        let sys = Arc::new(sys);
        let window = self.window_for(&sys);
        // Not both: the GPU would build a new shader for every keystroke, and the page's
        // WebGL waits for its rasterizer when it does; a held slider's shader is built
        // once, then only its constants change, and the analysis of every value it passes
        // would be thrown away.
        if held {
            self.model.edit.prefetch = None;
        } else {
            self.prefetch_analysis(&sys, window.clone(), platform);
        }
        if self.model.edit.prefetch.is_some() {
            self.model.edit.preview = None;
            return;
        }
        let (slice, nx, ny) = window;
        let request = GpuHeatmapRequest {
            system: &sys,
            slice: &slice,
            nx,
            ny,
            closed: self.heatmap.closed_loop,
            scale: self.heatmap.scale(),
        };
        self.model.edit.preview = match platform.gpu_heatmap(&request) {
            Some(Ok(texture)) => Some(Preview {
                texture,
                closed: request.closed,
                system: Arc::clone(&sys),
                slice,
                gpu: platform.gpu_name().unwrap_or_else(|| "the GPU".into()),
            }),
            Some(Err(e)) => {
                self.model.status = format!("no GPU preview of the edit: {e}");
                None
            }
            None => None,
        };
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
        self.model.edit.prefetch = None;
        if platform.workers() == 0 {
            return;
        }
        let (slice, nx, ny) = window.clone();
        let job = AnalysisJob::new(Arc::clone(sys), slice, nx, ny);
        let job = Background::spawn_remote(job, self.model.system_generation, platform);
        if job.on_workers() {
            self.model.edit.prefetch = Some(Prefetch {
                system: Arc::clone(sys),
                window,
                analysis: Ahead::Asked(Box::new(job)),
            });
        }
    }
}
