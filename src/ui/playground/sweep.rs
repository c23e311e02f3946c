//! The parameter plane of the system on screen: started once the window's analysis is in
//! (natively one job on a thread, on the web one shard per worker request), its cells taken
//! in every frame as they are decided, started again when the system or the view's axes
//! and cells change; and a click on the map, which moves the nominal values as an edit.

use std::sync::Arc;

use super::Playground;
use super::model::SweepMap;
use crate::jobs::sweep::{CellSink, SweepJob};
use crate::jobs::{Background, poll_slot};
use crate::ui::Platform;
use crate::ui::views::params::MoveNominal;

/// Requests per worker a plane is cut into on the web (so that cells come in as the
/// shards finish, and every worker has one).
const SHARDS_PER_WORKER: usize = 4;

impl Playground {
    /// Takes in the cells decided since the last frame, advances in-frame jobs within
    /// `budget_secs`, and (re)starts the plane where the system or the asked plane changed.
    pub(super) fn poll_sweep(&mut self, platform: &dyn Platform, budget_secs: f64) {
        let start = web_time::Instant::now();
        for slot in &mut self.model.sweep_jobs {
            let left = (budget_secs - start.elapsed().as_secs_f64()).max(0.0);
            let _ = poll_slot(slot, left);
        }
        self.model.sweep_jobs.retain(Option::is_some);
        self.take_cells();
        let Some(sys) = self.model.system.clone() else {
            return;
        };
        let wanted = self.params.spec(&sys);
        let current = self
            .model
            .sweep
            .as_ref()
            .is_some_and(|m| Arc::ptr_eq(&m.system, &sys) && Some(&m.spec) == wanted.as_ref());
        if current {
            return;
        }
        let Some(spec) = wanted else {
            self.stop_sweep();
            self.model.sweep = None;
            return;
        };
        // As the conditions check: after the window's analysis, so as not to delay the map.
        if self.model.analysis_job.is_some() {
            return;
        }
        self.stop_sweep();
        let sc = &sys.scenario;
        let n = spec.cells;
        let sink = CellSink::default();
        let workers = platform.workers();
        let shards = if workers > 0 {
            (workers * SHARDS_PER_WORKER).min(n * n)
        } else {
            1
        };
        let set_up = SweepJob::shards(sc, &spec, shards, &sink);
        let (plane, jobs) = match set_up {
            Ok((plane, jobs)) => (Ok(plane), jobs),
            Err(e) => (Err(chain(&e)), Vec::new()),
        };
        let generation = self.model.system_generation;
        self.model.sweep_sink = sink;
        self.model.sweep_jobs = jobs
            .into_iter()
            .map(|job| {
                Some(if workers > 0 {
                    Background::spawn_remote(job, generation, platform)
                } else {
                    Background::spawn(job, generation, platform)
                })
            })
            .collect();
        self.model.sweep = Some(SweepMap {
            system: sys,
            plane,
            cells: vec![None; n * n],
            spec,
        });
        // A synchronous platform (headless rendering) has already decided them.
        self.poll_sweep_cells();
    }

    /// Drops the plane's jobs (their workers skip or stop them).
    fn stop_sweep(&mut self) {
        self.model.sweep_jobs.clear();
    }

    /// Polls the jobs without a budget and takes their cells in.
    fn poll_sweep_cells(&mut self) {
        for slot in &mut self.model.sweep_jobs {
            let _ = poll_slot(slot, 0.0);
        }
        self.model.sweep_jobs.retain(Option::is_some);
        self.take_cells();
    }

    /// Moves the cells the jobs decided into the map.
    fn take_cells(&mut self) {
        let Some(map) = self.model.sweep.as_mut() else {
            return;
        };
        let Ok(mut fresh) = self.model.sweep_sink.lock() else {
            return;
        };
        let n = map.spec.cells;
        for c in fresh.drain(..) {
            if c.i < n && c.j < n {
                let k = c.j * n + c.i;
                map.cells[k] = Some(c);
            }
        }
    }

    /// Whether the plane is still being decided.
    pub(super) fn sweeping(&self) -> bool {
        !self.model.sweep_jobs.is_empty()
    }

    /// Moves the nominal values to a clicked point of the map: the same edit as the
    /// sliders' (adopted at once, undoable); every panel follows the new system.
    pub fn move_nominal(&mut self, to: MoveNominal) {
        for (name, value) in [to.x, to.y] {
            if name == crate::core::verify::sweep::C_BAR {
                self.editor.c_bar = value;
            } else if let Some(p) = self.editor.params.iter_mut().find(|p| p.name == name) {
                p.value = value;
            }
        }
        self.model.edit.stop_waiting();
        self.rebuild();
    }
}

/// An error and its causes on one line.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(c) = source {
        s.push_str(": ");
        s.push_str(&c.to_string());
        source = c.source();
    }
    s
}
