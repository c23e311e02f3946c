//! The parameter plane as a job ([`SweepJob`]): the resumable
//! [`Sweep`] deciding its cells a few at a time, each
//! decided cell handed at once to a [`CellSink`] the UI drains every frame (so the map is
//! drawn as it is decided, whether the job runs on a thread or in frames); or one shard of
//! the cells on a web worker, answered as the JSON of its cells.
//!
//! Cells are decided by box counts, not by the clock (see the sweep), so a cell is the same
//! on a thread, in frames, on a worker or from the CLI's `sweep`.

use std::sync::{Arc, Mutex};

use super::request::{Remote, RemoteError, Request};
use super::resumable::Resumable;
use crate::core::model::scenario::Scenario;
use crate::core::verify::sweep::{Sweep, SweepCell, SweepError, SweepResult, SweepSpec};

/// Where a job puts each cell as soon as it is decided (the UI takes them out).
pub type CellSink = Arc<Mutex<Vec<SweepCell>>>;

/// The cells of one sweep (or of one shard `(k, of)` of it) as a job.
pub struct SweepJob {
    scenario: Scenario,
    spec: SweepSpec,
    shard: Option<(usize, usize)>,
    /// Set up on the first slice (a job sent to a worker never builds its own).
    sweep: Option<Sweep>,
    sink: CellSink,
    /// A worker's answer has been put into the sink.
    answered: bool,
    /// Cells this job decides, and how many it has put into the sink.
    total: usize,
    delivered: usize,
}

impl SweepJob {
    /// The cells of `spec` over `scenario` (all, or shard `k` of `of`), into `sink`.
    /// Checks the spec at once (the same checks as the CLI's).
    pub fn new(
        scenario: &Scenario,
        spec: SweepSpec,
        shard: Option<(usize, usize)>,
        sink: CellSink,
    ) -> Result<Self, SweepError> {
        let mut probe = Sweep::new(scenario, spec.clone())?;
        if let Some((k, of)) = shard {
            probe.shard(k, of);
        }
        Ok(Self {
            scenario: scenario.clone(),
            spec,
            shard,
            total: probe.remaining(),
            sweep: Some(probe),
            sink,
            answered: false,
            delivered: 0,
        })
    }

    /// The plane of `spec` cut into `of` shards (contiguous runs of cells), one job each,
    /// for workers: the sweep is set up once here (to check the spec and to give the
    /// plane's axes and ranges); a shard sets up its own only if its worker fails.
    pub fn shards(
        scenario: &Scenario,
        spec: &SweepSpec,
        of: usize,
        sink: &CellSink,
    ) -> Result<(SweepResult, Vec<Self>), SweepError> {
        let probe = Sweep::new(scenario, spec.clone())?;
        let total = probe.remaining();
        let of = of.clamp(1, total.max(1));
        let jobs = (1..=of)
            .map(|k| Self {
                scenario: scenario.clone(),
                spec: spec.clone(),
                shard: Some((k, of)),
                sweep: None,
                sink: Arc::clone(sink),
                answered: false,
                total: k * total / of - (k - 1) * total / of,
                delivered: 0,
            })
            .collect();
        Ok((probe.result(), jobs))
    }

    fn deliver(&mut self, cells: Vec<SweepCell>) {
        self.delivered += cells.len();
        if let Ok(mut s) = self.sink.lock() {
            s.extend(cells);
        }
    }
}

/// Decides the cells of a spec (all, or one shard): what a worker answers.
pub fn decide_cells(
    scenario: &Scenario,
    spec: &SweepSpec,
    shard: Option<(usize, usize)>,
) -> Result<Vec<SweepCell>, SweepError> {
    let mut sweep = Sweep::new(scenario, spec.clone())?;
    if let Some((k, of)) = shard {
        sweep.shard(k, of);
    }
    Ok(sweep.advance(f64::INFINITY))
}

impl Resumable for SweepJob {
    type Output = usize;

    /// Decides cells for about `budget_secs` (at least one: a cell is not split).
    fn advance(&mut self, budget_secs: f64) -> bool {
        if self.answered {
            return true;
        }
        if self.sweep.is_none() {
            // A shard whose worker failed: set up here (its spec was checked).
            match Sweep::new(&self.scenario, self.spec.clone()) {
                Ok(mut s) => {
                    if let Some((k, of)) = self.shard {
                        s.shard(k, of);
                    }
                    self.sweep = Some(s);
                }
                Err(_) => return true,
            }
        }
        let Some(sweep) = self.sweep.as_mut() else {
            return true;
        };
        let cells = sweep.advance(budget_secs);
        let done = sweep.is_done();
        self.deliver(cells);
        done
    }

    /// The number of cells delivered (all of them once `advance` said done).
    fn finish(mut self) -> usize {
        while !self.advance(f64::INFINITY) {}
        self.delivered
    }

    fn progress(&self) -> Option<f32> {
        Some(self.delivered as f32 / self.total.max(1) as f32)
    }
}

impl Remote for SweepJob {
    fn request(&mut self) -> Option<Request> {
        Some(Request::Sweep {
            scenario: self.scenario.clone(),
            spec: self.spec.clone(),
            shard: self.shard,
        })
    }

    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError> {
        let out: Result<Vec<SweepCell>, String> =
            serde_json::from_slice(reply).map_err(|e| RemoteError::Malformed(e.to_string()))?;
        let cells = out.map_err(RemoteError::Worker)?;
        self.deliver(cells);
        self.answered = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RANGED: &str = r#"
states = ["x1", "x2"]
f = ["-a*x1 + b*x2", "-2*x2"]
g = [["0"], ["1"]]
[params]
a = { value = 3.0, range = [0.5, 4.0] }
b = { value = 0.0, range = [-2.0, 2.0] }
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#;

    #[test]
    fn sweep_job_in_slices_and_shards_on_workers_deliver_the_same_cells_as_one_sweep() {
        let sc = Scenario::from_toml(RANGED).unwrap();
        let spec = SweepSpec::new("a", "b", 4);
        let whole = decide_cells(&sc, &spec, None).unwrap();
        let sink = CellSink::default();
        let mut job = SweepJob::new(&sc, spec.clone(), None, Arc::clone(&sink)).unwrap();
        let mut slices = 0;
        while !job.advance(0.0) {
            slices += 1;
        }
        assert!(slices > 0, "one cell per slice at a zero budget");
        assert_eq!(job.finish(), 16);
        let mut got = sink.lock().unwrap().clone();
        got.sort_by_key(|c| (c.j, c.i));
        let mut want = whole.clone();
        want.sort_by_key(|c| (c.j, c.i));
        assert_eq!(got, want);
        // Two shards through the worker protocol (serve), as the web build sends them.
        let sink = CellSink::default();
        let (_, jobs) = SweepJob::shards(&sc, &spec, 2, &sink).unwrap();
        for mut job in jobs {
            let request = job.request().unwrap();
            let reply = crate::jobs::serve(&request).unwrap();
            job.absorb(&reply).unwrap();
            assert!(job.advance(0.0));
        }
        // A shard whose worker failed decides its cells here.
        let fallback = CellSink::default();
        let (_, jobs) = SweepJob::shards(&sc, &spec, 3, &fallback).unwrap();
        let delivered: usize = jobs.into_iter().map(SweepJob::finish).sum();
        assert_eq!(delivered, 16);
        assert_eq!(fallback.lock().unwrap().len(), 16);
        let mut got = sink.lock().unwrap().clone();
        got.sort_by_key(|c| (c.j, c.i));
        assert_eq!(got, want);
    }
}
