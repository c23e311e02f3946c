//! The background jobs ([`Job`]s for a [`Background`](super::background::Background)): the
//! analysis of the system on screen (μ maps row by row, then H, Σ, nullclines, equilibria
//! and the conditions) as [`AnalysisJob`], and the design assistant's — the certifier, the
//! largest-box search ([`GrowJob`]) and the synthesis ([`SynthesisRun`]). Each runs on a
//! worker thread natively or in slices per frame on the web, with the same code.

use std::sync::Arc;

use super::background::Job;
use crate::core::design::synthesis::Synthesis;
use crate::core::verify::certify::{Certificate, Certifier};
use crate::core::verify::invariance::{BoxGrower, LargestBox};

use crate::core::analysis::{self, ConditionsReport, Grid, Slice};
use crate::core::model::system::{Evaluator, Field, Loop, System};

/// An equilibrium in the plotted plane with the eigenvalues (re, im) of its Jacobian.
pub type Equilibrium = ([f64; 2], Vec<(f64, f64)>);

/// Everything the views draw that is expensive to compute.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Request counter this answers.
    pub generation: u64,
    /// The system every field below was computed for: views draw from it, never from a
    /// newer system whose analysis is still running.
    pub system: Arc<System>,
    /// Window and slice.
    pub slice: Slice,
    /// μ(∂f/∂x).
    pub mu_open: Grid,
    /// μ(∂F+/∂x).
    pub mu_plus: Grid,
    /// μ(∂F-/∂x).
    pub mu_minus: Grid,
    /// H over the window.
    pub h: Grid,
    /// Σ polylines.
    pub sigma: Vec<Vec<[f64; 2]>>,
    /// Σ vertices classified by the signs of σ± = ∇H·F±.
    pub sigma_kind: Vec<Vec<SigmaKind>>,
    /// Zero sets of the two plotted closed-loop field components.
    pub nullclines: [Vec<Vec<[f64; 2]>>; 2],
    /// Equilibria of the closed loop in the slice, with Jacobian eigenvalues (re, im).
    pub equilibria: Vec<Equilibrium>,
    /// The three conditions over C_d.
    pub conditions: ConditionsReport,
    /// Fraction of the window in S+.
    pub fraction_s_plus: f64,
    /// Compute time of the maps (s).
    pub map_secs: f64,
}

/// What a plot's bounds are relative to: the plotted axes and C_d's ranges on them. When
/// it changes (new axes, a new scenario) the old bounds mean nothing and are reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotFrame {
    axes: (usize, usize),
    ranges_bits: [[u64; 2]; 2],
}

impl PlotFrame {
    /// The frame of an analysis.
    pub fn of(an: &Analysis) -> Self {
        let range = |i: usize| an.system.scenario.range(i).map(f64::to_bits);
        Self {
            axes: (an.slice.ax, an.slice.ay),
            ranges_bits: [range(an.slice.ax), range(an.slice.ay)],
        }
    }

    /// Stores this frame as the one drawn; true when it differs from the previous one.
    pub fn replaces(self, drawn: &mut Option<Self>) -> bool {
        drawn.replace(self) != Some(self)
    }
}

/// A step-wise analysis job.
pub struct AnalysisJob {
    sys: Arc<System>,
    generation: u64,
    slice: Slice,
    nx: usize,
    ny: usize,
    conditions_grid: usize,
    row: usize,
    open: Vec<f64>,
    plus: Vec<f64>,
    minus: Vec<f64>,
    map_secs: f64,
}

impl AnalysisJob {
    /// A job for a system over a slice at nx×ny.
    pub fn new(
        sys: Arc<System>,
        generation: u64,
        slice: Slice,
        nx: usize,
        ny: usize,
        conditions_grid: usize,
    ) -> Self {
        let len = nx * ny;
        Self {
            sys,
            generation,
            slice,
            nx,
            ny,
            conditions_grid,
            row: 0,
            open: vec![0.0; len],
            plus: vec![0.0; len],
            minus: vec![0.0; len],
            map_secs: 0.0,
        }
    }

    /// Maps rows until `budget_secs` has passed: the whole map at once on all cores when
    /// the budget is unbounded, else four rows at a time (the web's in-frame path).
    fn map_rows(&mut self, budget_secs: f64) {
        let start = web_time::Instant::now();
        let sys = Arc::clone(&self.sys);
        let (nx, ny) = (self.nx, self.ny);
        let loops = [Loop::Open, Loop::Plus, Loop::Minus];
        if budget_secs.is_infinite() && self.row == 0 {
            let [open, plus, minus] =
                loops.map(|l| analysis::mu_map(&sys, l, &self.slice, nx, ny).values);
            (self.open, self.plus, self.minus) = (open, plus, minus);
            self.row = ny;
        }
        let mut scratch = loops.map(|l| sys.jacobian_program(l).scratch());
        while self.row < ny {
            for _ in 0..4 {
                if self.row >= ny {
                    break;
                }
                let r = self.row;
                let span = r * nx..(r + 1) * nx;
                let outs = [&mut self.open, &mut self.plus, &mut self.minus];
                for ((l, s), out) in loops.iter().zip(&mut scratch).zip(outs) {
                    let row = &mut out[span.clone()];
                    analysis::mu_row(&sys, *l, &self.slice, nx, ny, r, s, row);
                }
                self.row += 1;
            }
            if start.elapsed().as_secs_f64() > budget_secs {
                break;
            }
        }
        self.map_secs += start.elapsed().as_secs_f64();
    }
}

impl Job for AnalysisJob {
    type Output = Analysis;

    /// The map is the part done in slices; Σ, the nullclines, the equilibria and the
    /// conditions follow in [`finish`](Job::finish).
    fn advance(&mut self, budget_secs: f64) -> bool {
        let start = web_time::Instant::now();
        self.map_rows(budget_secs);
        self.row >= self.ny && start.elapsed().as_secs_f64() <= budget_secs
    }

    fn progress(&self) -> Option<f32> {
        Some(self.row as f32 / (self.ny as f32 + 1.0))
    }

    fn finish(mut self) -> Analysis {
        if self.row < self.ny {
            self.map_rows(f64::INFINITY);
        }
        let sys = self.sys.as_ref();
        let (nx, ny) = (self.nx, self.ny);
        let grid = |values: Vec<f64>| Grid {
            nx,
            ny,
            values,
            slice: self.slice.clone(),
        };
        let mu_open = grid(std::mem::take(&mut self.open));
        let mu_plus = grid(std::mem::take(&mut self.plus));
        let mu_minus = grid(std::mem::take(&mut self.minus));
        let h = h_grid(sys, &mu_open);
        let sigma = analysis::sigma_polylines(&h);
        let sigma_kind = classify_sigma(sys, &self.slice, &sigma);
        let fraction_s_plus = analysis::fractions(&h).s_plus;
        let nullclines = nullclines(sys, &self.slice, &h);
        let equilibria = equilibria(sys, &self.slice);
        let conditions = analysis::check_conditions(sys, self.conditions_grid);
        Analysis {
            generation: self.generation,
            system: Arc::clone(&self.sys),
            slice: self.slice.clone(),
            mu_open,
            mu_plus,
            mu_minus,
            h,
            sigma,
            sigma_kind,
            nullclines,
            equilibria,
            conditions,
            fraction_s_plus,
            map_secs: self.map_secs,
        }
    }
}

/// What the flow does at a point of Σ, from σ± = ∇H·F± (F⁺ acts where H > 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SigmaKind {
    /// σ⁺σ⁻ > 0: both fields point the same way across Σ.
    Crossing,
    /// σ⁺ ≤ 0 ≤ σ⁻: both fields point towards Σ (Filippov sliding).
    AttractiveSliding,
    /// σ⁺ ≥ 0 ≥ σ⁻ (not crossing): both point away; solutions are not unique there.
    RepulsiveSliding,
}

impl SigmaKind {
    /// The class of a point with σ⁺ = `sp`, σ⁻ = `sm`.
    pub fn of(sp: f64, sm: f64) -> Self {
        if sp * sm > 0.0 {
            Self::Crossing
        } else if sp <= 0.0 && sm >= 0.0 {
            Self::AttractiveSliding
        } else {
            Self::RepulsiveSliding
        }
    }
}

/// The plotted 2×2 block (a b; c d) of the closed loop's Jacobian at x (∂F⁺/∂x where
/// H > 0, ∂F⁻/∂x otherwise); `j` is n×n scratch.
fn plane_jacobian(
    ev: &mut Evaluator<'_>,
    x: &[f64],
    (ax, ay): (usize, usize),
    j: &mut [f64],
) -> (f64, f64, f64, f64) {
    let n = x.len();
    let h = ev.h_value(x);
    ev.jacobian(if h > 0.0 { Loop::Plus } else { Loop::Minus }, x, j);
    (
        j[ax * n + ax],
        j[ax * n + ay],
        j[ay * n + ax],
        j[ay * n + ay],
    )
}

/// H on the grid of `mu_open` (μ + c_bar when automatic, the typed H otherwise).
pub fn h_grid(sys: &System, mu_open: &Grid) -> Grid {
    if sys.auto_switching() {
        let mut g = mu_open.clone();
        for v in &mut g.values {
            *v += sys.c_bar;
        }
        g
    } else {
        analysis::h_map(sys, &mu_open.slice, mu_open.nx, mu_open.ny)
    }
}

/// Classifies Σ vertices by σ± = grad H·F±.
pub fn classify_sigma(sys: &System, slice: &Slice, sigma: &[Vec<[f64; 2]>]) -> Vec<Vec<SigmaKind>> {
    let mut ev = sys.evaluator();
    let n = sys.n;
    let (mut fp, mut fm, mut u, mut g) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; sys.m], vec![0.0; n]);
    sigma
        .iter()
        .map(|line| {
            line.iter()
                .map(|p| {
                    let mut x = slice.base.clone();
                    x[slice.ax] = p[0];
                    x[slice.ay] = p[1];
                    ev.field(Field::Plus, &x, &mut fp, &mut u);
                    ev.field(Field::Minus, &x, &mut fm, &mut u);
                    ev.grad_h(&x, &mut g);
                    let sp: f64 = g.iter().zip(&fp).map(|(a, b)| a * b).sum();
                    let sm: f64 = g.iter().zip(&fm).map(|(a, b)| a * b).sum();
                    SigmaKind::of(sp, sm)
                })
                .collect()
        })
        .collect()
}

/// The closed-loop field at x (F+ where H > 0, F- elsewhere).
pub fn closed_field(
    ev: &mut crate::core::model::system::Evaluator<'_>,
    x: &[f64],
    dx: &mut [f64],
    u: &mut [f64],
) {
    let h = ev.h_value(x);
    ev.field(if h > 0.0 { Field::Plus } else { Field::Minus }, x, dx, u);
}

fn nullclines(sys: &System, slice: &Slice, h: &Grid) -> [Vec<Vec<[f64; 2]>>; 2] {
    let (nx, ny) = (h.nx.min(160), h.ny.min(160));
    let mut ev = sys.evaluator();
    let n = sys.n;
    let (mut dx, mut u) = (vec![0.0; n], vec![0.0; sys.m]);
    let mut comp = [vec![0.0; nx * ny], vec![0.0; nx * ny]];
    for iy in 0..ny {
        for ix in 0..nx {
            let x = slice.state_at(ix, iy, nx, ny);
            closed_field(&mut ev, &x, &mut dx, &mut u);
            comp[0][iy * nx + ix] = dx[slice.ax];
            comp[1][iy * nx + ix] = dx[slice.ay];
        }
    }
    let [c0, c1] = comp;
    let g = |values| Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    };
    [
        analysis::sigma_polylines(&g(c0)),
        analysis::sigma_polylines(&g(c1)),
    ]
}

/// Equilibria of the closed loop in the plotted plane, by Newton from a grid of seeds.
fn equilibria(sys: &System, slice: &Slice) -> Vec<Equilibrium> {
    let n = sys.n;
    let mut ev = sys.evaluator();
    let (mut dx, mut u) = (vec![0.0; n], vec![0.0; sys.m]);
    let mut j = vec![0.0; n * n];
    let mut found: Vec<Equilibrium> = Vec::new();
    let (ax, ay) = (slice.ax, slice.ay);
    let span = ((slice.x[1] - slice.x[0]).powi(2) + (slice.y[1] - slice.y[0]).powi(2)).sqrt();
    for sy in 0..8 {
        for sx in 0..8 {
            let mut x = slice.state_at(sx, sy, 8, 8);
            let mut ok = false;
            for _ in 0..40 {
                closed_field(&mut ev, &x, &mut dx, &mut u);
                let (a, b, c, d) = plane_jacobian(&mut ev, &x, (ax, ay), &mut j);
                let det = a * d - b * c;
                if !det.is_finite() || det.abs() < 1e-14 {
                    break;
                }
                let (f0, f1) = (dx[ax], dx[ay]);
                let s0 = (d * f0 - b * f1) / det;
                let s1 = (-c * f0 + a * f1) / det;
                x[ax] -= s0;
                x[ay] -= s1;
                if !(x[ax].is_finite() && x[ay].is_finite()) {
                    break;
                }
                if s0.hypot(s1) < 1e-12 * span.max(1.0) {
                    closed_field(&mut ev, &x, &mut dx, &mut u);
                    ok = dx[ax].hypot(dx[ay]) < 1e-8;
                    break;
                }
            }
            let inside = x[ax] >= slice.x[0]
                && x[ax] <= slice.x[1]
                && x[ay] >= slice.y[0]
                && x[ay] <= slice.y[1];
            if ok
                && inside
                && !found
                    .iter()
                    .any(|(p, _)| (p[0] - x[ax]).hypot(p[1] - x[ay]) < 1e-6 * span.max(1.0))
            {
                let (a, b, c, d) = plane_jacobian(&mut ev, &x, (ax, ay), &mut j);
                let tr = a + d;
                let det = a * d - b * c;
                let disc = tr * tr / 4.0 - det;
                let eig = if disc >= 0.0 {
                    vec![(tr / 2.0 + disc.sqrt(), 0.0), (tr / 2.0 - disc.sqrt(), 0.0)]
                } else {
                    vec![(tr / 2.0, (-disc).sqrt()), (tr / 2.0, -(-disc).sqrt())]
                };
                found.push(([x[ax], x[ay]], eig));
            }
            if found.len() >= 12 {
                return found;
            }
        }
    }
    found
}

/// The synthesis as a closure for [`Once`](super::background::Once).
pub type SynthesisRun = Box<dyn FnOnce() -> Result<Synthesis, String> + Send>;

/// The largest-box search as a [`Job`].
pub struct GrowJob {
    grower: BoxGrower,
    found: Option<LargestBox>,
}

impl GrowJob {
    /// The job of a started search.
    pub fn new(grower: BoxGrower) -> Self {
        Self {
            grower,
            found: None,
        }
    }
}

impl Job for GrowJob {
    type Output = LargestBox;

    fn advance(&mut self, budget_secs: f64) -> bool {
        if self.found.is_none() {
            self.found = self.grower.step_for(budget_secs);
        }
        self.found.is_some()
    }

    fn finish(mut self) -> LargestBox {
        while !self.advance(f64::INFINITY) {}
        self.found.expect("advance said done")
    }
}

/// The certifier advances in slices and can be stopped for what it proved so far.
impl Job for Certifier {
    type Output = Certificate;

    fn advance(&mut self, budget_secs: f64) -> bool {
        self.step_for(budget_secs)
    }

    fn finish(self) -> Certificate {
        Certifier::finish(self)
    }
}
