//! The resumable branch-and-bound [`Certifier`]: a queue of boxes judged, split along the
//! axis that helps most, settled as leaves; the finished [`super::Certificate`].

use web_time::Instant;

use super::counterexample::search_violations;
use super::judge::{Judgement, Quantities};
use super::{Certificate, CertifyOptions, Counterexample, LeafBox, Obstacle, Verdict};

use crate::core::expr::interval::Interval;
use crate::core::model::system::System;
use crate::core::verify::enclosure::Enclosed;
use crate::core::verify::error::CertifyError;

/// How far a child of a split is from settled: a child that is settled (certified, or
/// failing everywhere) scores best; otherwise its excess says how far it is from certified.
fn split_score(j: &Judgement) -> f64 {
    if j.excess <= 0.0 || j.fails_with.is_some() {
        f64::NEG_INFINITY
    } else {
        j.excess
    }
}

struct Pending {
    bx: Vec<Interval>,
    depth: u32,
    judgement: Option<Judgement>,
}

/// A resumable branch-and-bound: call [`Certifier::step`] until it says it is done (the
/// playground runs a slice per frame on the web), then [`Certifier::finish`].
pub struct Certifier {
    q: Quantities,
    opts: CertifyOptions,
    /// Breadth first, so a budget cut leaves coarse undecided boxes spread over C_d
    /// rather than one corner explored to the bottom.
    queue: std::collections::VecDeque<Pending>,
    leaves: Vec<LeafBox>,
    counterexample: Option<Counterexample>,
    evaluated: usize,
    certified_volume: f64,
    total_volume: f64,
    /// Axes with a non-degenerate range.
    axes: Vec<usize>,
    scale: Vec<f64>,
    work: Enclosed,
    near_sigma: Enclosed,
    /// Points a local search found where a condition seems to fail, to be proved first.
    candidates: Vec<Vec<f64>>,
    /// Why the undecided leaves are undecided, counted.
    obstacles: std::collections::BTreeMap<Obstacle, usize>,
    started: Instant,
    exhausted: bool,
    /// The uncertain parameters' names and ranges in this run.
    parameter_ranges: Vec<(String, [f64; 2])>,
}

impl Certifier {
    /// Sets up a run over the scenario's box C_d × P (P: the uncertain parameters' ranges).
    pub fn new(sys: &System, opts: CertifyOptions) -> Result<Self, CertifyError> {
        Self::over_box(sys, &sys.certify_box(), opts)
    }

    /// Sets up a run over a given box: one `[lo, hi]` per state, then optionally one per
    /// uncertain parameter (the scenario's ranges when left out).
    pub fn over_box(
        sys: &System,
        region: &[[f64; 2]],
        opts: CertifyOptions,
    ) -> Result<Self, CertifyError> {
        let mut region = region.to_vec();
        if region.len() == sys.n {
            region.extend(sys.uncertain_params().iter().map(|(_, _, r)| *r));
        }
        let names = sys.variable_names();
        let dims = names.len();
        if region.len() != dims {
            return Err(CertifyError::Dimension {
                expected: dims,
                got: region.len(),
            });
        }
        for (i, r) in region.iter().enumerate() {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(CertifyError::Unbounded {
                    state: names[i].clone(),
                    lo: r[0],
                    hi: r[1],
                });
            }
        }
        let region = &region[..];
        let q = Quantities::new(sys, opts.delta)?;
        let candidates = search_violations(sys, region, q.rate, q.cond2_by_construction);
        Ok(Self::with_quantities(q, region, &names, candidates, opts))
    }

    /// A run over a full box (states then parameters, checked by the caller) with
    /// quantities compiled before (a sweep compiles them once for all its cells) and the
    /// points to try first.
    pub(crate) fn with_quantities(
        q: Quantities,
        region: &[[f64; 2]],
        names: &[String],
        candidates: Vec<Vec<f64>>,
        opts: CertifyOptions,
    ) -> Self {
        let (n, dims) = (q.n, region.len());
        let axes: Vec<usize> = (0..dims).filter(|&i| region[i][1] > region[i][0]).collect();
        let scale: Vec<f64> = (0..dims)
            .map(|i| (region[i][1] - region[i][0]).max(f64::MIN_POSITIVE))
            .collect();
        let parameter_ranges = (n..dims).map(|i| (names[i].clone(), region[i])).collect();
        let bx: Vec<Interval> = region.iter().map(|r| Interval::new(r[0], r[1])).collect();
        Self {
            q,
            opts,
            queue: std::collections::VecDeque::from([Pending {
                bx,
                depth: 0,
                judgement: None,
            }]),
            leaves: Vec::new(),
            counterexample: None,
            evaluated: 0,
            certified_volume: 0.0,
            total_volume: 1.0,
            axes,
            scale,
            work: Enclosed::default(),
            near_sigma: Enclosed::default(),
            candidates,
            obstacles: Default::default(),
            started: Instant::now(),
            exhausted: false,
            parameter_ranges,
        }
    }

    fn volume(&self, bx: &[Interval]) -> f64 {
        self.axes
            .iter()
            .map(|&i| (bx[i].hi - bx[i].lo) / self.scale[i])
            .product()
    }

    fn leaf(&mut self, p: &Pending, verdict: Verdict) {
        if verdict == Verdict::Certified {
            self.certified_volume += self.volume(&p.bx);
        }
        if verdict == Verdict::Undecided {
            let why = p
                .judgement
                .and_then(|j| j.obstacle)
                .unwrap_or(Obstacle::Margin);
            *self.obstacles.entry(why).or_default() += 1;
        }
        self.leaves.push(LeafBox {
            lo: p.bx.iter().map(|i| i.lo).collect(),
            hi: p.bx.iter().map(|i| i.hi).collect(),
            verdict,
            depth: p.depth,
        });
    }

    /// Processes up to `max_boxes` boxes; returns true when the run is over (nothing left,
    /// or the budget is spent).
    pub fn step(&mut self, max_boxes: usize) -> bool {
        if self.prove_candidates() {
            return true;
        }
        for _ in 0..max_boxes {
            if self.evaluated >= self.opts.max_boxes
                || self.started.elapsed().as_secs_f64() > self.opts.time_limit_secs
            {
                self.exhausted = !self.queue.is_empty();
                return true;
            }
            let Some(p) = self.queue.pop_front() else {
                return true;
            };
            if self.process(p) {
                return true;
            }
        }
        self.queue.is_empty()
    }

    /// The local search's points first: a failing law is refuted at once. True when that
    /// ends the run.
    fn prove_candidates(&mut self) -> bool {
        for x in std::mem::take(&mut self.candidates) {
            self.evaluated += 1;
            if self.counterexample.is_none()
                && let Some(cx) = self.q.violation_at(&x, &mut self.work)
            {
                self.counterexample = Some(cx);
                if self.opts.stop_at_counterexample {
                    return true;
                }
            }
        }
        false
    }

    /// Judges one box, then closes it as a leaf or queues its best split. True when a
    /// counterexample ends the run.
    fn process(&mut self, mut p: Pending) -> bool {
        let j = match p.judgement {
            Some(j) => j,
            None => {
                self.evaluated += 1;
                self.q.judge(&p.bx, &mut self.work, &mut self.near_sigma)
            }
        };
        p.judgement = Some(j);
        if j.excess <= 0.0 {
            self.leaf(&p, Verdict::Certified);
            return false;
        }
        let centre: Vec<f64> = p.bx.iter().map(|i| i.mid()).collect();
        let violation = self
            .q
            .violation_at(&centre, &mut self.work)
            .or_else(|| self.q.sigma_violation(&p.bx, &mut self.work));
        let violated = violation.is_some();
        // A violation of condition 3 lives on Σ (measure zero): no sub-box fails
        // everywhere, so like a structural obstacle it stops splitting at the floor.
        let on_sigma = violation.as_ref().is_some_and(|c| c.condition == 3);
        if let Some(cx) = violation
            && self.counterexample.is_none()
        {
            self.counterexample = Some(cx);
        }
        if violated && self.opts.stop_at_counterexample {
            self.leaf(&p, Verdict::Counterexample);
            // Whatever is left is not looked at: it counts as undecided.
            return true;
        }
        if let Some((condition, mu_lower)) = j.fails_with {
            return self.fails_everywhere(&p, centre, condition, mu_lower);
        }
        if self.at_floor(&p, &j, on_sigma) {
            let v = if violated {
                Verdict::Counterexample
            } else {
                Verdict::Undecided
            };
            self.leaf(&p, v);
            return false;
        }
        match self.best_split(&p) {
            Some((a, b)) => {
                self.queue.push_back(a);
                self.queue.push_back(b);
            }
            None => self.leaf(&p, Verdict::Undecided),
        }
        false
    }

    /// A box proved to fail on all of it (inside S⁺ or S⁻, F continuous, every matrix of the
    /// Jacobian's enclosure — Clarke's at kinks — above the limit): a counterexample even
    /// where no single point could be proved. True when that ends the run.
    fn fails_everywhere(
        &mut self,
        p: &Pending,
        centre: Vec<f64>,
        condition: u8,
        mu_lower: f64,
    ) -> bool {
        self.leaf(p, Verdict::Counterexample);
        if self.counterexample.is_some() {
            return false;
        }
        let (x, params) = self.q.split_point(centre);
        self.counterexample = Some(Counterexample {
            x,
            params,
            condition,
            mu_lower,
            limit: -self.q.rate,
            h_residual: None,
        });
        self.opts.stop_at_counterexample
    }

    /// Whether a box is split no further: at the depth limit, with no axis to split, or
    /// small enough while blocked by a structural obstacle (2⁻¹⁰ of C_d per axis: a jump,
    /// an undefined point, a kink of H on Σ does not go away by splitting) or holding a
    /// proved violation on Σ (2⁻⁶ per axis: enough to draw where Σ fails).
    fn at_floor(&self, p: &Pending, j: &Judgement, on_sigma: bool) -> bool {
        let structural_floor = 10 * self.axes.len() as u32;
        let structural = j.obstacle.is_some_and(Obstacle::structural);
        let sigma_floor = 6 * self.axes.len() as u32;
        p.depth >= self.opts.max_depth
            || self.axes.is_empty()
            || (structural && p.depth >= structural_floor)
            || (on_sigma && p.depth >= sigma_floor)
    }

    /// Tries each axis and keeps the split whose worse half is best (None: no axis can be
    /// split in floats).
    fn best_split(&mut self, p: &Pending) -> Option<(Pending, Pending)> {
        let mut best: Option<((f64, f64, f64), Pending, Pending)> = None;
        for &i in &self.axes {
            let iv = p.bx[i];
            let mid = iv.mid();
            if !(mid > iv.lo && mid < iv.hi) {
                continue;
            }
            let mut a = p.bx.clone();
            let mut b = p.bx.clone();
            a[i] = Interval::new(iv.lo, mid);
            b[i] = Interval::new(mid, iv.hi);
            let ja = self.q.judge(&a, &mut self.work, &mut self.near_sigma);
            let jb = self.q.judge(&b, &mut self.work, &mut self.near_sigma);
            let (ea, eb) = (split_score(&ja), split_score(&jb));
            self.evaluated += 2;
            // Lexicographic: the lower worse half, then the lower better half (a split
            // that settles one side wins a tie), then the widest side.
            let rel = (iv.hi - iv.lo) / self.scale[i];
            let key = (ea.max(eb), ea.min(eb), -rel);
            let better = |k: &(f64, f64, f64)| {
                key.0
                    .total_cmp(&k.0)
                    .then(key.1.total_cmp(&k.1))
                    .then(key.2.total_cmp(&k.2))
                    .is_lt()
            };
            if best.as_ref().is_none_or(|(k, _, _)| better(k)) {
                let child = |bx, judgement| Pending {
                    bx,
                    depth: p.depth + 1,
                    judgement: Some(judgement),
                };
                best = Some((key, child(a, ja), child(b, jb)));
            }
        }
        best.map(|(_, a, b)| (a, b))
    }

    /// Processes boxes for about `secs` seconds of wall time (the playground's frame slice);
    /// returns true when the run is over.
    pub fn step_for(&mut self, secs: f64) -> bool {
        let t0 = Instant::now();
        loop {
            // 16 boxes between looks at the clock: a slice of a frame on the web stays short
            // even where a box costs a millisecond.
            if self.step(16) {
                return true;
            }
            if t0.elapsed().as_secs_f64() >= secs {
                return false;
            }
        }
    }

    /// Boxes evaluated so far.
    pub fn evaluated(&self) -> usize {
        self.evaluated
    }

    /// Leaves closed so far (for drawing progress).
    pub fn leaves(&self) -> &[LeafBox] {
        &self.leaves
    }

    /// The certificate; boxes still queued count as undecided.
    pub fn finish(mut self) -> Certificate {
        let pending = std::mem::take(&mut self.queue);
        let exhausted = self.exhausted || !pending.is_empty();
        for p in &pending {
            self.leaf(p, Verdict::Undecided);
        }
        let count = |v: Verdict| self.leaves.iter().filter(|b| b.verdict == v).count();
        let certified = count(Verdict::Certified);
        let undecided = count(Verdict::Undecided);
        let counterexample_boxes = count(Verdict::Counterexample);
        let verdict = if self.counterexample.is_some() || counterexample_boxes > 0 {
            Verdict::Counterexample
        } else if undecided == 0 {
            Verdict::Certified
        } else {
            Verdict::Undecided
        };
        Certificate {
            verdict,
            counterexample: self.counterexample.clone(),
            certified,
            undecided,
            counterexample_boxes,
            evaluated: self.evaluated,
            max_depth_reached: self.leaves.iter().map(|b| b.depth).max().unwrap_or(0),
            rate: self.q.rate,
            certified_fraction: self.certified_volume / self.total_volume,
            elapsed_secs: self.started.elapsed().as_secs_f64(),
            budget_exhausted: exhausted,
            notes: {
                let mut notes = self.q.notes.clone();
                for (o, k) in &self.obstacles {
                    notes.push(format!("{k} undecided box(es): {}", o.describe()));
                }
                if !self.parameter_ranges.is_empty() {
                    notes.insert(
                        0,
                        format!(
                            "uncertain plant: every verdict is over C_d × P, {} (f and g at every such value; u± and H implemented with the nominal values); a counterexample names its parameter values",
                            super::parameter_qualifier(&self.parameter_ranges)
                        ),
                    );
                }
                notes
            },
            parameter_ranges: self.parameter_ranges,
            obstacles: self.obstacles.into_iter().collect(),
            boxes: self.leaves,
        }
    }
}
