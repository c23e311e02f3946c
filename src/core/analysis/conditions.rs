//! The three conditions of Theorem 3 checked on a grid of C_d and at Σ points found by
//! bisection on its edges (evidence, not a proof: `verify` proves).

use super::grid::lerp;
use super::regions::{Region, classify, sigma_on_edge};
use crate::core::model::measure::NormKind;
use crate::core::model::system::{Field, Loop, System};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One condition's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionResult {
    /// 1, 2 or 3.
    pub id: u8,
    /// Whether it holds at every checked point.
    pub holds: bool,
    /// The worst value (largest μ for 1 and 2, largest |μ| for 3); None if no point was checked.
    pub worst: Option<f64>,
    /// Where the worst value is attained.
    pub at: Option<Vec<f64>>,
    /// How many points were checked.
    pub points: usize,
    /// Points where the value is NaN/inf (division by zero etc.).
    pub undefined: usize,
    /// The first undefined point.
    pub undefined_at: Option<Vec<f64>>,
    /// The limit the worst value is compared against (−c̄ for 1 and 2, 0 for 3).
    pub limit: f64,
    /// The uncertain parameters' values (by name) where the worst value is attained;
    /// None when the scenario has no uncertain parameter or no point was checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst_params: Option<BTreeMap<String, f64>>,
    /// The uncertain parameters' values at the first undefined point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub undefined_params: Option<BTreeMap<String, f64>>,
}

/// The three conditions of Theorem 3 over C_d.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionsReport {
    /// All three hold.
    pub holds: bool,
    /// c = min(c1, c2) with c_i = −max μ over the set (None when both sets are empty).
    pub rate: Option<f64>,
    /// Conditions 1, 2, 3.
    pub conditions: Vec<ConditionResult>,
    /// Norm used.
    pub norm: NormKind,
    /// The desired rate c̄.
    pub c_bar: f64,
    /// Grid points per axis.
    pub grid: usize,
    /// Number of Σ points located.
    pub sigma_points: usize,
    /// Σ points where the automatic H has two active branches (or a |·| kink).
    pub ambiguous_branch_points: usize,
    /// Σ points where ∇H vanishes (|∇H|·diam C_d ≤ 1e-8·max|H|): 0 is not a regular value
    /// of H there, the theorem does not apply, and the check fails.
    pub singular_sigma_points: usize,
    /// The first such point.
    pub singular_at: Option<Vec<f64>>,
    /// Where f, g, u± or H may jump in C_d: the theorem needs them C¹, the check fails.
    pub discontinuities: Vec<crate::core::model::system::Discontinuity>,
    /// How many values of the uncertain parameters the grid was checked at (see
    /// [`parameter_samples`]); 0 when the scenario has none.
    #[serde(default)]
    pub parameter_samples: usize,
}

#[derive(Debug)]
struct Acc {
    worst: f64,
    at: Option<Vec<f64>>,
    points: usize,
    undefined: usize,
    undefined_at: Option<Vec<f64>>,
}

impl Acc {
    fn new() -> Self {
        Self {
            worst: f64::NEG_INFINITY,
            at: None,
            points: 0,
            undefined: 0,
            undefined_at: None,
        }
    }
    fn push(&mut self, v: f64, x: &[f64]) {
        self.points += 1;
        if !v.is_finite() {
            self.undefined += 1;
            if self.undefined_at.is_none() {
                self.undefined_at = Some(x.to_vec());
            }
        } else if v > self.worst {
            self.worst = v;
            self.at = Some(x.to_vec());
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        self.points += o.points;
        self.undefined += o.undefined;
        if self.undefined_at.is_none() {
            self.undefined_at = o.undefined_at;
        }
        if o.worst > self.worst {
            self.worst = o.worst;
            self.at = o.at;
        }
        self
    }
    /// The condition's result: it holds when every point was defined and `within` accepts
    /// the worst value.
    fn result(self, id: u8, limit: f64, within: impl FnOnce(f64) -> bool) -> ConditionResult {
        let worst = self.at.as_ref().map(|_| self.worst);
        let ok_value = worst.is_none_or(within);
        ConditionResult {
            id,
            holds: ok_value && self.undefined == 0,
            worst,
            at: self.at,
            points: self.points,
            undefined: self.undefined,
            undefined_at: self.undefined_at,
            limit,
            worst_params: None,
            undefined_params: None,
        }
    }
}

/// The axes of the C_d grid: states with a `[region]` range are sampled, the others fixed.
fn grid_axes(sys: &System, grid: usize, samples: usize) -> Vec<Vec<f64>> {
    let sc = &sys.scenario;
    let (ax, ay) = sc.view_axes();
    let sampled: Vec<usize> = (0..sys.n)
        .filter(|&i| sc.has_range(i) || i == ax || i == ay)
        .collect();
    let d = sampled.len().max(1);
    let max_total = 4.0e6f64 / samples.max(1) as f64;
    let per = grid
        .min(max_total.powf(1.0 / d as f64).floor() as usize)
        .max(2);
    (0..sys.n)
        .map(|i| {
            if sampled.contains(&i) {
                let r = sc.range(i);
                (0..per).map(|k| lerp(r, k, per)).collect()
            } else {
                vec![sc.fixed_value(i)]
            }
        })
        .collect()
}

/// Checks the three conditions of Theorem 3 on a grid over C_d (states without a range are
/// held at their `[view] fixed` value) and at Σ points found by bisection on grid edges,
/// at each of the uncertain parameters' [`parameter_samples`] (the report keeps the worst).
pub fn check_conditions(sys: &System, grid: usize) -> ConditionsReport {
    let mut check = ConditionsCheck::new(sys, grid);
    while !check.advance(sys, usize::MAX) {}
    check.finish(sys)
}

/// Grid points per chunk of pass 1, Σ points per chunk of pass 2.
const GRID_CHUNK: usize = 4096;
const SIGMA_CHUNK: usize = 256;

/// Values of each parameter beside P's corners, centre and the nominal values, with the
/// others at their nominal values, in [`parameter_samples`].
pub const SAMPLES_PER_AXIS: usize = 5;

/// The values of the uncertain parameters the grid check is run at: P's corners (all 2^q
/// for q ≤ 3, else the all-low and all-high ones), its centre, the nominal values, and
/// [`SAMPLES_PER_AXIS`] evenly spaced values of each parameter with the others nominal
/// (duplicates dropped). One empty sample when the system has no uncertain parameter.
pub fn parameter_samples(sys: &System) -> Vec<Vec<f64>> {
    let p: Vec<[f64; 2]> = sys.uncertain_params().iter().map(|(_, _, r)| *r).collect();
    let q = p.len();
    if q == 0 {
        return vec![Vec::new()];
    }
    let nominal = sys.nominal_params();
    let mut out = vec![nominal.clone()];
    out.push(p.iter().map(|r| 0.5 * (r[0] + r[1])).collect());
    if q <= 3 {
        for mask in 0..(1usize << q) {
            out.push(
                p.iter()
                    .enumerate()
                    .map(|(k, r)| r[(mask >> k) & 1])
                    .collect(),
            );
        }
    } else {
        out.push(p.iter().map(|r| r[0]).collect());
        out.push(p.iter().map(|r| r[1]).collect());
    }
    for (k, r) in p.iter().enumerate() {
        for i in 0..SAMPLES_PER_AXIS {
            let mut v = nominal.clone();
            v[k] = lerp(*r, i, SAMPLES_PER_AXIS);
            out.push(v);
        }
    }
    let mut unique: Vec<Vec<f64>> = Vec::new();
    for v in out {
        if !unique.contains(&v) {
            unique.push(v);
        }
    }
    unique
}

/// The conditions check as resumable work, for callers that must not block (the UI
/// thread of the web build): for each parameter sample, pass 1 over the grid points, then
/// pass 2 over the Σ points pass 1 located, both in chunks merged in order, so that any
/// sequence of [`advance`](Self::advance) calls yields the report [`check_conditions`] gives.
#[derive(Debug)]
pub struct ConditionsCheck {
    axes: Vec<Vec<f64>>,
    total: usize,
    /// The parameter values to check at, and the one being checked.
    samples: Vec<Vec<f64>>,
    sample: usize,
    /// The next grid point of pass 1 (== `total` when pass 1 is done).
    next_point: usize,
    pass: GridPass,
    /// The next Σ point of pass 2.
    next_sigma: usize,
    acc: Option<SigmaAcc>,
    /// The report over the samples done so far.
    done: Option<ConditionsReport>,
}

impl ConditionsCheck {
    /// The check of `sys` on a grid of `grid` points per sampled axis (fewer when the
    /// product times the number of parameter samples would pass 4e6 points), at each of
    /// the [`parameter_samples`].
    pub fn new(sys: &System, grid: usize) -> Self {
        let samples = parameter_samples(sys);
        let axes = grid_axes(sys, grid, samples.len());
        let total = axes.iter().map(Vec::len).product();
        Self {
            axes,
            total,
            samples,
            sample: 0,
            next_point: 0,
            pass: GridPass::empty(),
            next_sigma: 0,
            acc: None,
            done: None,
        }
    }

    /// Works through up to `chunks` chunks (in parallel where there are cores, merged in
    /// order); true when [`finish`](Self::finish) may be called. `sys` must be the system
    /// the check was made for.
    pub fn advance(&mut self, sys: &System, chunks: usize) -> bool {
        if self.sample >= self.samples.len() {
            return true;
        }
        let p = &self.samples[self.sample];
        if self.next_point < self.total {
            let starts: Vec<usize> = (self.next_point..self.total)
                .step_by(GRID_CHUNK)
                .take(chunks)
                .collect();
            let axes = &self.axes;
            let total = self.total;
            let results: Vec<GridPass> = starts
                .par_iter()
                .map(|&s| grid_chunk(sys, p, axes, s..(s + GRID_CHUNK).min(total)))
                .collect();
            for r in results {
                self.pass.absorb(r);
            }
            self.next_point = starts
                .last()
                .map_or(total, |&s| (s + GRID_CHUNK).min(total));
            return false;
        }
        let singular_grad = self.singular_grad();
        let acc = self.acc.get_or_insert_with(|| SigmaAcc {
            plus: std::mem::replace(&mut self.pass.plus, Acc::new()),
            minus: std::mem::replace(&mut self.pass.minus, Acc::new()),
            ..SigmaAcc::new()
        });
        let rest = &self.pass.sigma[self.next_sigma..];
        let take = rest.len().min(chunks.saturating_mul(SIGMA_CHUNK));
        let results: Vec<SigmaAcc> = rest[..take]
            .par_chunks(SIGMA_CHUNK)
            .map(|pts| sigma_chunk(sys, p, pts, singular_grad))
            .collect();
        for r in results {
            *acc = std::mem::replace(acc, SigmaAcc::new()).merge(r);
        }
        self.next_sigma += take;
        if self.next_sigma < self.pass.sigma.len() {
            return false;
        }
        // This sample is done: fold its report into the others' and start the next.
        let acc = self.acc.take().unwrap_or_else(SigmaAcc::new);
        let mut r = report(sys, &self.axes, acc);
        label_params(sys, &mut r, p);
        self.done = Some(match self.done.take() {
            Some(d) => merge(d, r),
            None => r,
        });
        self.sample += 1;
        self.next_point = 0;
        self.next_sigma = 0;
        self.pass = GridPass::empty();
        self.sample >= self.samples.len()
    }

    /// Fraction of the points (grid and Σ, over the parameter samples) checked so far.
    pub fn progress(&self) -> f32 {
        let sigma = self.pass.sigma.len();
        let done = self.next_point + self.next_sigma;
        // Σ points are few beside the grid until pass 1 has found them all.
        let this = done as f32 / (self.total + sigma).max(1) as f32;
        ((self.sample as f32 + this) / self.samples.len().max(1) as f32).min(1.0)
    }

    /// The report; call after [`advance`](Self::advance) said done.
    pub fn finish(mut self, sys: &System) -> ConditionsReport {
        while !self.advance(sys, usize::MAX) {}
        let mut r = self.done.take().unwrap_or_else(|| {
            let mut r = report(sys, &self.axes, SigmaAcc::new());
            label_params(sys, &mut r, &[]);
            r
        });
        r.parameter_samples = if sys.n_params() == 0 {
            0
        } else {
            self.samples.len()
        };
        r
    }

    /// |∇H| below which a Σ point counts as singular, relative to max |H| and diam C_d.
    fn singular_grad(&self) -> f64 {
        let diameter = self
            .axes
            .iter()
            .map(|a| (a[a.len() - 1] - a[0]).powi(2))
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        1e-8 * self.pass.h_max.max(1.0) / diameter
    }
}

/// Names the parameter values `p` where each condition's worst and first undefined
/// values of one sample's report were found.
fn label_params(sys: &System, r: &mut ConditionsReport, p: &[f64]) {
    if sys.n_params() == 0 {
        return;
    }
    let named: BTreeMap<String, f64> = sys
        .uncertain_params()
        .iter()
        .zip(p)
        .map(|((k, _, _), v)| (k.clone(), *v))
        .collect();
    for c in &mut r.conditions {
        c.worst_params = c.at.as_ref().map(|_| named.clone());
        c.undefined_params = c.undefined_at.as_ref().map(|_| named.clone());
    }
}

/// The report over two sets of parameter samples: the worst of each condition (and where,
/// at which parameter values), the counts summed, the smaller rate.
fn merge(a: ConditionsReport, b: ConditionsReport) -> ConditionsReport {
    let conditions = a
        .conditions
        .into_iter()
        .zip(b.conditions)
        .map(|(x, y)| {
            let (undefined_at, undefined_params) = if x.undefined_at.is_some() {
                (x.undefined_at, x.undefined_params)
            } else {
                (y.undefined_at, y.undefined_params)
            };
            // A failing sample's worst before a passing one's (condition 3 is judged
            // relative to the jump's size, not by the |μ| reported).
            let y_first = match (x.worst, y.worst) {
                (_, None) => false,
                (None, Some(_)) => true,
                (Some(wx), Some(wy)) => (!y.holds && x.holds) || (y.holds == x.holds && wy > wx),
            };
            let (worst, at, worst_params) = if y_first {
                (y.worst, y.at, y.worst_params)
            } else {
                (x.worst, x.at, x.worst_params)
            };
            ConditionResult {
                id: x.id,
                holds: x.holds && y.holds,
                worst,
                at,
                points: x.points + y.points,
                undefined: x.undefined + y.undefined,
                undefined_at,
                limit: x.limit,
                worst_params,
                undefined_params,
            }
        })
        .collect();
    let rate = match (a.rate, b.rate) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    };
    ConditionsReport {
        holds: a.holds && b.holds,
        rate,
        conditions,
        sigma_points: a.sigma_points + b.sigma_points,
        ambiguous_branch_points: a.ambiguous_branch_points + b.ambiguous_branch_points,
        singular_sigma_points: a.singular_sigma_points + b.singular_sigma_points,
        singular_at: a.singular_at.or(b.singular_at),
        ..a
    }
}

/// The report from the merged accumulators.
fn report(sys: &System, axes: &[Vec<f64>], acc: SigmaAcc) -> ConditionsReport {
    let c_bar = sys.c_bar();
    let tol = 1e-9 * c_bar.abs().max(1.0);
    let (a1, a2, a3) = (acc.plus, acc.minus, acc.cond3);
    let c1 = a1.at.as_ref().map(|_| -a1.worst);
    let c2 = a2.at.as_ref().map(|_| -a2.worst);
    let rate = match (c1, c2) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (Some(a), None) | (None, Some(a)) => Some(a),
        (None, None) => None,
    };
    let sigma_points = a3.points;
    let r1 = a1.result(1, -c_bar, |w| w <= -c_bar + tol);
    let r2 = a2.result(2, -c_bar, |w| w <= -c_bar + tol);
    // Condition 3 is judged relative to the jump's size (worst_rel), |μ| itself is reported.
    let worst_rel = acc.worst_rel;
    let r3 = a3.result(3, 0.0, |_| worst_rel <= 1e-9);
    let (singular_sigma_points, singular_at) = acc.singular;
    let discontinuities = sys.discontinuities().to_vec();
    ConditionsReport {
        holds: r1.holds
            && r2.holds
            && r3.holds
            && singular_sigma_points == 0
            && discontinuities.is_empty(),
        rate,
        conditions: vec![r1, r2, r3],
        norm: sys.norm.kind,
        c_bar,
        grid: axes.iter().map(Vec::len).max().unwrap_or(0),
        sigma_points,
        ambiguous_branch_points: acc.ambiguous,
        singular_sigma_points,
        singular_at,
        discontinuities,
        parameter_samples: 0,
    }
}

/// What the grid points contribute: conditions 1 and 2 where H ≥ 0 (≤ 0), the Σ points
/// located on grid edges, and max |H|.
#[derive(Debug)]
struct GridPass {
    plus: Acc,
    minus: Acc,
    sigma: Vec<Vec<f64>>,
    h_max: f64,
}

impl GridPass {
    fn empty() -> Self {
        Self {
            plus: Acc::new(),
            minus: Acc::new(),
            sigma: Vec::new(),
            h_max: 0.0,
        }
    }

    /// Merges the next chunk's contribution (chunks in order).
    fn absorb(&mut self, r: GridPass) {
        let plus = std::mem::replace(&mut self.plus, Acc::new());
        self.plus = plus.merge(r.plus);
        let minus = std::mem::replace(&mut self.minus, Acc::new());
        self.minus = minus.merge(r.minus);
        self.sigma.extend(r.sigma);
        self.h_max = self.h_max.max(r.h_max);
    }
}

/// The grid point with linear index `idx` (first axis fastest), and its multi-index.
fn grid_point(axes: &[Vec<f64>], mut idx: usize) -> (Vec<f64>, Vec<usize>) {
    let n = axes.len();
    let mut x = vec![0.0; n];
    let mut ix = vec![0; n];
    for i in 0..n {
        ix[i] = idx % axes[i].len();
        idx /= axes[i].len();
        x[i] = axes[i][ix[i]];
    }
    (x, ix)
}

/// Pass 1 over the grid points `range`.
fn grid_chunk(
    sys: &System,
    p: &[f64],
    axes: &[Vec<f64>],
    range: std::ops::Range<usize>,
) -> GridPass {
    let n = sys.n;
    let mut ev = sys.evaluator();
    ev.set_params(p);
    let mut a1 = Acc::new();
    let mut a2 = Acc::new();
    let mut sigma = Vec::new();
    let mut h_max = 0.0f64;
    let mut j = vec![0.0; n * n];
    for idx in range {
        let (x, ix) = grid_point(axes, idx);
        let h = ev.h_value(&x);
        if h.is_finite() {
            h_max = h_max.max(h.abs());
        }
        let scale = 1.0;
        let region = classify(h, scale);
        for (acc, side, l) in [
            (&mut a1, Region::SPlus, Loop::Plus),
            (&mut a2, Region::SMinus, Loop::Minus),
        ] {
            if matches!(region, Region::Sigma | Region::Undefined) || region == side {
                ev.jacobian(l, &x, &mut j);
                let v = if region == Region::Undefined {
                    f64::NAN
                } else {
                    sys.norm.mu(&j, n)
                };
                acc.push(v, &x);
            }
        }
        if region == Region::Sigma {
            sigma.push(x.clone());
        }
        if !h.is_finite() {
            continue;
        }
        // Edges to the next point along each sampled axis.
        for i in 0..n {
            if ix[i] + 1 >= axes[i].len() {
                continue;
            }
            let mut y = x.clone();
            y[i] = axes[i][ix[i] + 1];
            if let Some(p) = sigma_on_edge(&mut ev, &x, &y, h) {
                sigma.push(p);
            }
        }
    }
    GridPass {
        plus: a1,
        minus: a2,
        sigma,
        h_max,
    }
}

/// What one chunk of Σ points contributes to the conditions.
#[derive(Debug)]
struct SigmaAcc {
    plus: Acc,
    minus: Acc,
    cond3: Acc,
    /// Largest |μ3| relative to the jump matrix's size.
    worst_rel: f64,
    ambiguous: usize,
    singular: (usize, Option<Vec<f64>>),
}

impl SigmaAcc {
    fn new() -> Self {
        Self {
            plus: Acc::new(),
            minus: Acc::new(),
            cond3: Acc::new(),
            worst_rel: 0.0,
            ambiguous: 0,
            singular: (0, None),
        }
    }

    fn merge(self, o: SigmaAcc) -> SigmaAcc {
        SigmaAcc {
            plus: self.plus.merge(o.plus),
            minus: self.minus.merge(o.minus),
            cond3: self.cond3.merge(o.cond3),
            worst_rel: self.worst_rel.max(o.worst_rel),
            ambiguous: self.ambiguous + o.ambiguous,
            singular: (
                self.singular.0 + o.singular.0,
                self.singular.1.or(o.singular.1),
            ),
        }
    }
}

/// Pass 2 over some Σ points: conditions 1 and 2 there, ∇H (ambiguous branches, vanishing
/// gradient) and condition 3's μ(g(u⁺ − u⁻)∇Hᵀ).
fn sigma_chunk(sys: &System, p: &[f64], pts: &[Vec<f64>], singular_grad: f64) -> SigmaAcc {
    let n = sys.n;
    let mut ev = sys.evaluator();
    ev.set_params(p);
    let mut acc = SigmaAcc::new();
    let mut j = vec![0.0; n * n];
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    let mut u = vec![0.0; sys.m];
    let mut grad = vec![0.0; n];
    let mut outer = vec![0.0; n * n];
    for x in pts {
        ev.jacobian(Loop::Plus, x, &mut j);
        acc.plus.push(sys.norm.mu(&j, n), x);
        ev.jacobian(Loop::Minus, x, &mut j);
        acc.minus.push(sys.norm.mu(&j, n), x);
        ev.field(Field::Plus, x, &mut fp, &mut u);
        ev.field(Field::Minus, x, &mut fm, &mut u);
        if ev.grad_h(x, &mut grad) {
            acc.ambiguous += 1;
        }
        let grad_norm = grad.iter().map(|v| v * v).sum::<f64>().sqrt();
        if grad_norm <= singular_grad {
            acc.singular.0 += 1;
            acc.singular.1.get_or_insert_with(|| x.clone());
        }
        for r in 0..n {
            for c in 0..n {
                outer[r * n + c] = (fp[r] - fm[r]) * grad[c];
            }
        }
        let mu3 = sys.norm.mu(&outer, n);
        let scale = sys.norm.induced_norm(&outer, n).max(1e-300);
        // The value reported is |μ| itself; the test is relative to the size of the
        // jump matrix, so that it is scale-free.
        if mu3.is_finite() {
            acc.cond3.push(mu3.abs(), x);
            acc.worst_rel = acc.worst_rel.max(mu3.abs() / scale.max(1.0));
        } else {
            acc.cond3.push(f64::NAN, x);
        }
    }
    acc
}
