//! A saddle's separatrices: its unstable manifold, integrated forward in time from the saddle
//! ± δ along the unstable eigenvector, and its stable manifold, integrated backward from ± δ
//! along the stable one, both with the pairs' Filippov simulator and options
//! ([`crate::jobs::pairs::pair_options`]), until they leave the window. Computed once per
//! analysis, one stretch of one branch at a time within a frame's budget.

use std::sync::Arc;

use web_time::Instant;

use crate::core::analysis::Slice;
use crate::core::analysis::linearization::{Eigenvector, Linearization};
use crate::core::model::system::System;
use crate::core::sim::{self, TerminationKind};
use crate::jobs::analysis::Analysis;

/// The start's distance from the saddle, as a fraction of the window's diagonal.
const DELTA: f64 = 1e-5;
/// Stretches of integration before a branch still inside the window is left there.
const MAX_STRETCHES: usize = 4;

/// One branch of a saddle's separatrices, in the plotted plane.
#[derive(Debug, Clone)]
pub struct Separatrix {
    /// Part of the stable manifold (else the unstable one).
    pub stable: bool,
    /// From the saddle outward.
    pub points: Vec<[f64; 2]>,
    state: Vec<f64>,
    stretch: f64,
    stretches: usize,
    done: bool,
}

impl Separatrix {
    /// Whether the branch is integrated as far as it goes.
    pub fn finished(&self) -> bool {
        self.done
    }

    /// The branch leaving the saddle `at` (a full state) along `side`·v: forward in time
    /// for an unstable eigenvector, backward for a stable one.
    fn start(slice: &Slice, at: &[f64], e: &Eigenvector, side: f64) -> Self {
        let (ax, ay) = (slice.ax, slice.ay);
        let diag = (slice.x[1] - slice.x[0]).hypot(slice.y[1] - slice.y[0]);
        let delta = DELTA * diag;
        let mut state = at.to_vec();
        state[ax] += side * delta * e.vector[0];
        state[ay] += side * delta * e.vector[1];
        // Long enough to grow from δ to the window at the eigenvalue's rate.
        let stretch = 1.2 * (1.0 / DELTA).ln() / e.value.abs();
        Self {
            stable: e.value < 0.0,
            points: vec![[at[ax], at[ay]], [state[ax], state[ay]]],
            state,
            stretch,
            stretches: 0,
            done: !(stretch.is_finite() && stretch > 0.0),
        }
    }

    /// Integrates one more stretch; the branch is done once it leaves the window (a little
    /// enlarged), stops moving, or the simulation ends early (escaping, blow-up).
    fn step(&mut self, sys: &System, slice: &Slice) {
        if self.done {
            return;
        }
        let (ax, ay) = (slice.ax, slice.ay);
        let (mx, my) = (
            0.05 * (slice.x[1] - slice.x[0]),
            0.05 * (slice.y[1] - slice.y[0]),
        );
        let inside = |p: [f64; 2]| {
            p[0] >= slice.x[0] - mx
                && p[0] <= slice.x[1] + mx
                && p[1] >= slice.y[0] - my
                && p[1] <= slice.y[1] + my
        };
        let opts = crate::jobs::pairs::pair_options(sys, self.stretch, self.stable);
        let tr = sim::simulate(sys, &self.state, &opts);
        let from = self.points.last().copied().unwrap_or([0.0; 2]);
        let mut left = false;
        for s in tr.states.iter().skip(1) {
            let p = [s[ax], s[ay]];
            self.points.push(p);
            if !inside(p) {
                left = true;
                break;
            }
        }
        self.stretches += 1;
        let to = self.points.last().copied().unwrap_or(from);
        let diag = (slice.x[1] - slice.x[0]).hypot(slice.y[1] - slice.y[0]);
        let moved = (to[0] - from[0]).hypot(to[1] - from[1]) > 1e-6 * diag;
        match tr.states.last() {
            Some(last) if !left && moved && tr.termination.kind == TerminationKind::Completed => {
                self.state = last.clone();
            }
            _ => self.done = true,
        }
        if self.stretches >= MAX_STRETCHES {
            self.done = true;
        }
    }
}

/// The four branches of a saddle at `at` (in the plane; the other states at the slice's
/// base), each integrated to the window's edge; none for another kind of equilibrium.
pub fn separatrices(
    sys: &System,
    slice: &Slice,
    at: [f64; 2],
    lin: &Linearization,
) -> Vec<Separatrix> {
    let mut branches = starts(slice, at, lin);
    for b in &mut branches {
        while !b.done {
            b.step(sys, slice);
        }
    }
    branches
}

fn starts(slice: &Slice, at: [f64; 2], lin: &Linearization) -> Vec<Separatrix> {
    let Some((unstable, stable)) = lin.saddle_directions() else {
        return Vec::new();
    };
    let mut x = slice.base.clone();
    x[slice.ax] = at[0];
    x[slice.ay] = at[1];
    [
        (unstable, 1.0),
        (unstable, -1.0),
        (stable, 1.0),
        (stable, -1.0),
    ]
    .iter()
    .map(|(e, side)| Separatrix::start(slice, &x, e, *side))
    .collect()
}

/// The separatrices of an analysis's saddles, computed a stretch at a time.
#[derive(Default)]
pub struct Separatrices {
    key: Option<Arc<Analysis>>,
    /// Every branch of every saddle, finished or not.
    pub branches: Vec<Separatrix>,
}

impl Separatrices {
    /// Continues (or restarts, for another analysis) until every branch of the saddles in
    /// `equilibria` is done or `deadline` passes (at least one stretch a call); true when
    /// done.
    pub fn advance(
        &mut self,
        an: &Arc<Analysis>,
        equilibria: &[([f64; 2], Linearization)],
        deadline: Option<Instant>,
    ) -> bool {
        if !self.key.as_ref().is_some_and(|k| Arc::ptr_eq(k, an)) {
            self.key = Some(Arc::clone(an));
            self.branches = equilibria
                .iter()
                .flat_map(|(p, lin)| starts(&an.slice, *p, lin))
                .collect();
        }
        while let Some(b) = self.branches.iter_mut().find(|b| !b.done) {
            b.step(&an.system, &an.slice);
            if deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
        }
        self.branches.iter().all(|b| b.done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::analysis::linearization::linearize;
    use crate::core::model::scenario::Scenario;

    fn system(f: [&str; 2]) -> System {
        let toml = format!(
            "states = [\"x1\", \"x2\"]\nf = [\"{}\", \"{}\"]\n[region]\nx1 = [-2.0, 2.0]\nx2 = [-2.0, 2.0]\n",
            f[0], f[1]
        );
        System::new(&Scenario::from_toml(&toml).unwrap()).unwrap()
    }

    /// The distance from p to the line through 0 along unit v.
    fn off_line(p: [f64; 2], v: [f64; 2]) -> f64 {
        (p[0] * v[1] - p[1] * v[0]).abs()
    }

    #[test]
    fn a_linear_saddles_separatrices_lie_on_its_eigenvector_lines() {
        // [[1, 2], [2, −2]]: λ = 2 along (2, 1)/√5, λ = −3 along (1, −2)/√5.
        let sys = system(["x1 + 2*x2", "2*x1 - 2*x2"]);
        let slice = Slice::from_system(&sys);
        let lin = linearize(&sys, &[0.0, 0.0], (0, 1));
        let s5 = 5f64.sqrt();
        let branches = separatrices(&sys, &slice, [0.0, 0.0], &lin);
        assert_eq!(branches.len(), 4);
        for b in &branches {
            let v = if b.stable {
                [1.0 / s5, -2.0 / s5]
            } else {
                [2.0 / s5, 1.0 / s5]
            };
            let far = b
                .points
                .iter()
                .map(|p| p[0].hypot(p[1]))
                .fold(0.0, f64::max);
            assert!(far > 2.0, "it reaches the window's edge: {far}");
            for p in &b.points {
                assert!(off_line(*p, v) < 1e-6, "{} {p:?}", b.stable);
            }
        }
        // The two branches of each manifold go opposite ways.
        let end = |b: &Separatrix| *b.points.last().unwrap();
        assert!(end(&branches[0])[0] * end(&branches[1])[0] < 0.0);
        assert!(end(&branches[2])[0] * end(&branches[3])[0] < 0.0);
    }

    #[test]
    fn a_nonlinear_saddles_separatrices_follow_their_closed_forms() {
        // x1' = x1, x2' = −x2 + x1²: stable manifold x1 = 0, unstable x2 = x1²/3.
        let sys = system(["x1", "-x2 + x1^2"]);
        let slice = Slice::from_system(&sys);
        let lin = linearize(&sys, &[0.0, 0.0], (0, 1));
        let branches = separatrices(&sys, &slice, [0.0, 0.0], &lin);
        assert_eq!(branches.iter().filter(|b| b.stable).count(), 2);
        for b in &branches {
            assert!(b.points.len() > 10);
            let reach = b
                .points
                .iter()
                .map(|p| p[0].abs().max(p[1].abs()))
                .fold(0.0, f64::max);
            assert!(reach > 2.0, "{reach}");
            for p in &b.points {
                if b.stable {
                    assert!(p[0].abs() < 1e-6, "{p:?}");
                } else {
                    assert!(
                        (p[1] - p[0] * p[0] / 3.0).abs() < 1e-6 * (1.0 + p[1].abs()),
                        "{p:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn separatrices_advance_a_stretch_at_a_time_past_the_deadline() {
        let sys = Arc::new(system(["x1", "-x2 + x1^2"]));
        let an = {
            use crate::jobs::Resumable;
            let slice = Slice::from_system(&sys);
            let mut job = crate::jobs::analysis::AnalysisJob::new(Arc::clone(&sys), slice, 32, 32);
            while !job.advance(f64::INFINITY) {}
            Arc::new(job.finish())
        };
        let eq: Vec<_> = an
            .equilibria
            .iter()
            .map(|(p, _)| (*p, linearize(&sys, &[p[0], p[1]], (0, 1))))
            .collect();
        assert_eq!(eq.len(), 1);
        let mut s = Separatrices::default();
        let mut calls = 1;
        while !s.advance(&an, &eq, Some(Instant::now())) {
            calls += 1;
        }
        assert!(calls >= 4, "one stretch a call: {calls}");
        assert_eq!(s.branches.len(), 4);
        assert!(s.branches.iter().all(|b| b.points.len() > 10));
    }
}
