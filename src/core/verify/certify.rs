//! Certified verification of Theorem 3's conditions on the whole box C_d by interval
//! branch-and-bound.
//!
//! The measures are built as expressions — μ1 and μ∞ as the max over columns/rows of
//! `a_jj + Σ|a_ij|` of W A W⁻¹, μ2 for n ≤ 2 by its closed form — and evaluated over boxes
//! with outward-rounded, decorated interval arithmetic ([`crate::core::expr::interval`]); μ2 for n ≥ 3
//! is enclosed from the interval symmetric part ([`sym_lambda_max`]: the midpoint's λmax
//! proved by a congruence plus Weyl's bound, a Rayleigh quotient below). A box is
//! *certified* when, everywhere in it:
//! - H is defined and continuous, and F⁺ (F⁻) is defined and continuous wherever the box
//!   may meet S̄⁺ (S̄⁻), with its Jacobian defined (|·|, min, max, sat kinks are allowed: F±
//!   is Lipschitz and the interval of the a.e. derivative covers Clarke's gradient);
//! - μ(∂F⁺/∂x) ≤ −c where it may meet S̄⁺ (H ≥ 0 somewhere), μ(∂F⁻/∂x) ≤ −c where it may
//!   meet S̄⁻, with c = c̄ − δ;
//! - where it may meet Σ: one branch of H alone can reach 0 there, it is C¹ with a
//!   component of ∇H bounded away from 0 (0 is a regular value), and
//!   μ(g(u⁺ − u⁻)∇Hᵀ) = 0 is proved exactly from the rank-one structure (no slack: for
//!   n ≥ 2 that measure is ≥ 0, so ≤ 0 is "= 0").
//!
//! A box that fails is split along the axis that lowers the worst excess most (each axis is
//! tried). A *counterexample* is proved, not observed: a point inside S⁺ (S⁻) where the
//! measure's expressions are continuous and μ's lower bound exceeds −c, or, for condition 3,
//! a bracket of a few ulps across Σ on which H provably changes sign and μ(g(u⁺ − u⁻)∇Hᵀ)
//! is provably > 0. Boxes left at the depth or time budget, or blocked by a structural
//! [`Obstacle`], are *undecided*, and the certificate says why.
//!
//! When H is the automatic μ(∂f/∂x) + c̄ and ∂F⁻/∂x is ∂f/∂x (u⁻ does not depend on x
//! through g u⁻, e.g. u⁻ = 0), condition 2 holds by the definition of S⁻ and is not
//! re-proved box by box; the certificate says so.
//!
//! Limits, stated in the certificate's notes: constants are the f64 values the parser read
//! (0.1 is the double nearest 0.1); libm's functions are taken to be within 4 ulps; a
//! non-diagonal weight W uses its floating-point inverse, and a metric P its floating-point
//! Cholesky factor, so the norm certified is the one they define.

use web_time::Instant;

use crate::core::expr::interval::{Decoration, Interval, IntervalProgram, Registers};
use crate::core::expr::{Graph, NodeId};
use crate::core::model::measure::{Norm, NormKind};
use crate::core::model::system::System;

/// Budgets and tolerances of a certification run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CertifyOptions {
    /// The certified rate is c̄ − δ (conditions 1 and 2; condition 3 is proved exactly).
    pub delta: f64,
    /// Maximum number of bisections from the whole box to a leaf.
    pub max_depth: u32,
    /// Wall-clock budget in seconds.
    pub time_limit_secs: f64,
    /// Budget on the number of boxes evaluated.
    pub max_boxes: usize,
    /// Stop at the first proved counterexample (the verdict is then known); false maps
    /// every box within the budget, for drawing.
    pub stop_at_counterexample: bool,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        Self {
            delta: 1e-6,
            max_depth: 48,
            time_limit_secs: 10.0,
            max_boxes: 2_000_000,
            stop_at_counterexample: true,
        }
    }
}

/// What a box (or the whole run) came to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The conditions hold everywhere in it.
    Certified,
    /// A point where a condition provably fails.
    Counterexample,
    /// Neither, within the budget.
    Undecided,
}

impl Verdict {
    /// "certified", "counterexample", "undecided".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Certified => "certified",
            Self::Counterexample => "counterexample",
            Self::Undecided => "undecided",
        }
    }
}

/// A leaf box of the branch-and-bound.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LeafBox {
    /// Lower corner.
    pub lo: Vec<f64>,
    /// Upper corner.
    pub hi: Vec<f64>,
    /// What was shown on it.
    pub verdict: Verdict,
    /// Number of bisections from the whole box.
    pub depth: u32,
}

/// A point where a condition provably fails.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Counterexample {
    /// The state.
    pub x: Vec<f64>,
    /// Which condition (1, 2 or 3).
    pub condition: u8,
    /// A proved lower bound of μ there (for condition 3, of μ(g(u⁺ − u⁻)∇Hᵀ)).
    pub mu_lower: f64,
    /// The limit it exceeds: −c for conditions 1 and 2, 0 for condition 3.
    pub limit: f64,
    /// For condition 3: |H| at the point, which bisection put on Σ up to this (the other
    /// conditions are proved exactly at `x`).
    pub h_residual: Option<f64>,
}

/// The outcome of a certification run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Certificate {
    /// Certified if every leaf is, counterexample if one was found, undecided otherwise.
    pub verdict: Verdict,
    /// The first counterexample found.
    pub counterexample: Option<Counterexample>,
    /// Leaves, in the order they were closed.
    pub boxes: Vec<LeafBox>,
    /// Number of certified leaves.
    pub certified: usize,
    /// Number of undecided leaves (including the boxes still queued when the budget ran out).
    pub undecided: usize,
    /// Number of leaves holding a counterexample.
    pub counterexample_boxes: usize,
    /// Boxes evaluated in all.
    pub evaluated: usize,
    /// Deepest leaf.
    pub max_depth_reached: u32,
    /// The rate proved, c̄ − δ.
    pub rate: f64,
    /// Fraction of the box volume (over its sampled axes) that is certified.
    pub certified_fraction: f64,
    /// Wall-clock time.
    pub elapsed_secs: f64,
    /// Whether the time or box budget stopped the run.
    pub budget_exhausted: bool,
    /// What was assumed or shown without boxes (condition 2 by construction, norm caveats,
    /// the rate), and why boxes stayed undecided.
    pub notes: Vec<String>,
    /// Why the undecided leaves are undecided, with how many leaves each.
    pub obstacles: Vec<(Obstacle, usize)>,
}

/// Errors setting up a certification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CertifyError {
    /// The automatic H with μ2 in n ≥ 3 has no closed form to bound from both sides.
    #[error(
        "certifying the automatic H for the 2-norm needs n ≤ 2 (no closed form of λmax for n = {0}); type H as an expression or use the 1 or ∞ norm"
    )]
    AutoH2(usize),
    /// The box has an infinite or reversed side.
    #[error("C_d must be a bounded box: state {state} has range [{lo}, {hi}]")]
    Unbounded {
        /// The state's name.
        state: String,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// δ not positive-or-zero and finite.
    #[error("delta must be finite and ≥ 0, got {0}")]
    Delta(f64),
    /// Theorem 3 proves a positive rate: c̄ − δ must be > 0.
    #[error(
        "the certified rate c̄ − δ = {c_bar} − {delta} must be positive (Theorem 3 needs c > 0)"
    )]
    Rate {
        /// c̄.
        c_bar: f64,
        /// δ.
        delta: f64,
    },
}

/// The branches of μ(A) as expressions, μ = max over them; `exact` is false when the max
/// is only an upper bound (Gershgorin for μ2, n ≥ 3).
pub fn mu_branches(graph: &mut Graph, norm: &Norm, a: &[NodeId], n: usize) -> (Vec<NodeId>, bool) {
    let t = transformed(graph, norm, a, n);
    let at = |i: usize, j: usize| t[i * n + j];
    match norm.kind {
        NormKind::One | NormKind::Inf => {
            let col = norm.kind == NormKind::One;
            let branches = (0..n)
                .map(|j| {
                    let mut acc = at(j, j);
                    for i in (0..n).filter(|&i| i != j) {
                        let e = if col { at(i, j) } else { at(j, i) };
                        let abs = graph.un(crate::core::expr::Un::Abs, e);
                        acc = graph.add(acc, abs);
                    }
                    acc
                })
                .collect();
            (branches, true)
        }
        NormKind::Two => {
            let half = graph.constant(0.5);
            let sym = |graph: &mut Graph, i: usize, j: usize| {
                if i == j {
                    at(i, i)
                } else {
                    let s = graph.add(at(i, j), at(j, i));
                    graph.mul(half, s)
                }
            };
            match n {
                1 => (vec![at(0, 0)], true),
                2 => {
                    let (a, c) = (at(0, 0), at(1, 1));
                    let b = sym(graph, 0, 1);
                    let sum = graph.add(a, c);
                    let mean = graph.mul(half, sum);
                    let diff = graph.sub(a, c);
                    let hd = graph.mul(half, diff);
                    let hd2 = graph.powi(hd, 2);
                    let b2 = graph.powi(b, 2);
                    let r2 = graph.add(hd2, b2);
                    let r = graph.un(crate::core::expr::Un::Sqrt, r2);
                    (vec![graph.add(mean, r)], true)
                }
                _ => {
                    let branches = (0..n)
                        .map(|i| {
                            let mut acc = at(i, i);
                            for j in (0..n).filter(|&j| j != i) {
                                let s = sym(graph, i, j);
                                let abs = graph.un(crate::core::expr::Un::Abs, s);
                                acc = graph.add(acc, abs);
                            }
                            acc
                        })
                        .collect();
                    (branches, false)
                }
            }
        }
    }
}

/// H as expressions, H = max over them: the branches of μ(∂f/∂x) + c̄ for the automatic H
/// (exact measures only), or the typed H alone. `graph` is a clone of the system's.
pub fn switching_branches(graph: &mut Graph, sys: &System) -> Result<Vec<NodeId>, CertifyError> {
    let sym = sys.symbolic();
    match sym.switching {
        None => {
            let (mut b, exact) = mu_branches(graph, &sys.norm, sym.jac_open, sys.n);
            if !exact {
                return Err(CertifyError::AutoH2(sys.n));
            }
            let cb = graph.constant(sys.c_bar);
            for e in &mut b {
                *e = graph.add(*e, cb);
            }
            Ok(b)
        }
        Some((h, _)) => Ok(vec![h]),
    }
}

/// W A W⁻¹ as expressions. A diagonal W is applied as (w_i · a_ij) / w_j so that interval
/// evaluation rounds the weights' ratio outwards.
fn transformed(graph: &mut Graph, norm: &Norm, a: &[NodeId], n: usize) -> Vec<NodeId> {
    if let Some(d) = norm.diagonal_weights() {
        let mut out = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let e = a[i * n + j];
                if i == j {
                    out.push(e);
                } else {
                    let wi = graph.constant(d[i]);
                    let wj = graph.constant(d[j]);
                    let p = graph.mul(wi, e);
                    out.push(graph.div(p, wj));
                }
            }
        }
        return out;
    }
    let Some((w, _)) = norm.weight() else {
        return a.to_vec();
    };
    let wi = inverse_constants(graph, norm, n);
    // T = W A, then T W⁻¹.
    let mut wa = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            wa.push(linear(graph, (0..n).map(|k| (w[i * n + k], a[k * n + j]))));
        }
    }
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            out.push(linear_nodes(
                graph,
                (0..n).map(|k| (wi[k * n + j], wa[i * n + k])),
            ));
        }
    }
    out
}

/// The entries of W⁻¹ for the (float) weight W as constants enclosing the exact inverse of
/// that W: with X the float inverse and R = I − W X in interval arithmetic, ‖R‖∞ = ρ < 1
/// gives W⁻¹ = X (I − R)⁻¹ within ‖X‖∞ ρ/(1 − ρ) of X entrywise. So the norm certified is
/// exactly |x| = |W x|, not one whose inverse was rounded.
fn inverse_constants(graph: &mut Graph, norm: &Norm, n: usize) -> Vec<NodeId> {
    let Some((w, x)) = norm.weight() else {
        return Vec::new();
    };
    let iv = Interval::point;
    let mut rho = Interval::point(0.0);
    let mut x_norm = Interval::point(0.0);
    for i in 0..n {
        let (mut row_r, mut row_x) = (Interval::point(0.0), Interval::point(0.0));
        for j in 0..n {
            let mut wx = Interval::point(0.0);
            for k in 0..n {
                wx = wx + iv(w[i * n + k]) * iv(x[k * n + j]);
            }
            let r = iv(if i == j { 1.0 } else { 0.0 }) - wx;
            row_r = row_r + r.abs();
            row_x = row_x + iv(x[i * n + j]).abs();
        }
        rho = rho.max(row_r);
        x_norm = x_norm.max(row_x);
    }
    let radius = if rho.hi < 0.5 {
        (x_norm * Interval::point(rho.hi) / (Interval::point(1.0) - Interval::point(rho.hi))).hi
    } else {
        f64::INFINITY
    };
    (0..n * n)
        .map(|k| {
            let c = x[k];
            let exact = Interval::new((iv(c) - iv(radius)).lo, (iv(c) + iv(radius)).hi);
            graph.enclosed_constant(c, exact)
        })
        .collect()
}

/// Σ c_k e_k for constant nodes c_k.
fn linear_nodes(graph: &mut Graph, terms: impl Iterator<Item = (NodeId, NodeId)>) -> NodeId {
    let mut acc = graph.constant(0.0);
    for (c, e) in terms {
        if graph.const_enclosure(c) != Some(Interval::point(0.0)) {
            let t = graph.mul(c, e);
            acc = graph.add(acc, t);
        }
    }
    acc
}

/// Interval enclosures of a set of expressions over boxes: the natural extension
/// intersected with the mean-value form q(B) ⊆ q(c) + Σ ∂q/∂x_i(B) (B_i − c_i), which
/// removes most of the dependency effect on small boxes. Each output comes with its
/// [`Decoration`] on the box. *Guards* are expressions evaluated for their values and
/// decorations only (no gradients), e.g. F± to know that they do not jump on the box.
#[derive(Debug, Clone)]
pub struct Enclosure {
    /// Outputs, then ∂output/∂x_i for every output, then the guards.
    program: IntervalProgram,
    /// Outputs and guards only (for the centre and for points).
    centre: IntervalProgram,
    n_outputs: usize,
    n_guards: usize,
    n: usize,
}

/// Values and decorations of an [`Enclosure`] over one box (outputs first, then guards).
#[derive(Debug, Clone, Default)]
pub struct Enclosed {
    /// One interval per output, then per guard.
    pub values: Vec<Interval>,
    /// One decoration per output, then per guard.
    pub decorations: Vec<Decoration>,
    all: Vec<Interval>,
    all_decorations: Vec<Decoration>,
    regs: Registers,
}

impl Enclosed {
    /// The weakest decoration over a range of outputs.
    pub fn weakest(&self, r: std::ops::Range<usize>) -> Decoration {
        self.decorations[r]
            .iter()
            .copied()
            .min()
            .unwrap_or(Decoration::Continuous)
    }
}

impl Enclosure {
    /// Compiles the outputs and their gradients (added to `graph`).
    pub fn new(graph: &mut Graph, outputs: &[NodeId], n: usize) -> Self {
        Self::with_guards(graph, outputs, &[], n)
    }

    /// Compiles the outputs with their gradients, and guards evaluated without.
    pub fn with_guards(graph: &mut Graph, outputs: &[NodeId], guards: &[NodeId], n: usize) -> Self {
        let mut all = outputs.to_vec();
        for &o in outputs {
            for i in 0..n {
                all.push(graph.diff(o, i as u32));
            }
        }
        all.extend(guards);
        let plain: Vec<NodeId> = outputs.iter().chain(guards).copied().collect();
        Self {
            program: IntervalProgram::new(graph, &all),
            centre: IntervalProgram::new(graph, &plain),
            n_outputs: outputs.len(),
            n_guards: guards.len(),
            n,
        }
    }

    /// Encloses every output over the box: the natural interval extension intersected with
    /// the mean-value form around the centre where that form is valid on the box (the
    /// output continuous there, its gradient defined: Lebourg's theorem, the interval of
    /// the a.e. derivative covering Clarke's gradient at |·|, min, max and sat kinks).
    pub fn enclose(&self, bx: &[Interval], e: &mut Enclosed) {
        let (no, n, ng) = (self.n_outputs, self.n, self.n_guards);
        let total = no * (1 + n) + ng;
        e.all.resize(total, Interval::ENTIRE);
        e.all_decorations.resize(total, Decoration::Undefined);
        self.program
            .eval_decorated(bx, &mut e.regs, &mut e.all, &mut e.all_decorations);
        let c: Vec<Interval> = bx.iter().map(|i| Interval::point(i.mid())).collect();
        let offsets: Vec<Interval> = bx.iter().zip(&c).map(|(b, c)| *b - *c).collect();
        e.values.resize(no + ng, Interval::ENTIRE);
        e.decorations.resize(no + ng, Decoration::Undefined);
        let mut at_c = vec![Interval::ENTIRE; no + ng];
        let mut dec_c = vec![Decoration::Undefined; no + ng];
        self.centre
            .eval_decorated(&c, &mut e.regs, &mut at_c, &mut dec_c);
        for k in 0..no {
            let mut v = e.all[k];
            let d = e.all_decorations[k];
            let grad = no + k * n..no + (k + 1) * n;
            let gradient_defined = e.all_decorations[grad.clone()]
                .iter()
                .all(|&g| g >= Decoration::Defined);
            if d == Decoration::Continuous && gradient_defined && dec_c[k] != Decoration::Undefined
            {
                let mut mv = at_c[k];
                for (i, off) in offsets.iter().enumerate() {
                    if off.lo == 0.0 && off.hi == 0.0 {
                        continue;
                    }
                    mv = mv + e.all[grad.start + i] * *off;
                }
                if let Some(both) = v.intersect(mv) {
                    v = both;
                }
            }
            e.values[k] = v;
            e.decorations[k] = d;
        }
        for g in 0..ng {
            e.values[no + g] = e.all[no * (1 + n) + g];
            e.decorations[no + g] = e.all_decorations[no * (1 + n) + g];
        }
    }

    /// Encloses the outputs and guards at a point (rounding only).
    pub fn at_point(&self, x: &[f64], e: &mut Enclosed) {
        let bx: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
        self.over_box_plain(&bx, e);
    }

    /// The natural extension of outputs and guards over a (small) box, no gradients.
    pub fn over_box_plain(&self, bx: &[Interval], e: &mut Enclosed) {
        let len = self.n_outputs + self.n_guards;
        e.values.resize(len, Interval::ENTIRE);
        e.decorations.resize(len, Decoration::Undefined);
        self.centre
            .eval_decorated(bx, &mut e.regs, &mut e.values, &mut e.decorations);
    }
}

/// How the measure of a matrix of expressions is enclosed over a box.
#[derive(Debug, Clone)]
enum MeasureForm {
    /// μ is the max of these outputs (exact: μ1, μ∞, μ2 for n ≤ 2).
    Branches(std::ops::Range<usize>),
    /// μ2 for n ≥ 3: these outputs are the upper triangle, row by row, of the symmetric
    /// part of W A W⁻¹; λmax is bounded by [`sym_lambda_max`].
    Symmetric(std::ops::Range<usize>),
}

impl MeasureForm {
    fn range(&self) -> std::ops::Range<usize> {
        match self {
            Self::Branches(r) | Self::Symmetric(r) => r.clone(),
        }
    }

    fn enclose(&self, v: &[Interval], n: usize) -> Interval {
        match self {
            Self::Branches(r) => max_of(&v[r.clone()]),
            Self::Symmetric(r) => sym_lambda_max(&v[r.clone()], n),
        }
    }
}

/// The outputs for μ(A) of a matrix of expressions in the certificate's norm.
fn measure_form(
    graph: &mut Graph,
    norm: &Norm,
    a: &[NodeId],
    n: usize,
    outputs: &mut Vec<NodeId>,
) -> MeasureForm {
    let start = outputs.len();
    if norm.kind == NormKind::Two && n >= 3 {
        let t = transformed(graph, norm, a, n);
        let half = graph.constant(0.5);
        for i in 0..n {
            for j in i..n {
                let e = if i == j {
                    t[i * n + i]
                } else {
                    let s = graph.add(t[i * n + j], t[j * n + i]);
                    graph.mul(half, s)
                };
                outputs.push(e);
            }
        }
        return MeasureForm::Symmetric(start..outputs.len());
    }
    let (b, _) = mu_branches(graph, norm, a, n);
    outputs.extend(b);
    MeasureForm::Branches(start..outputs.len())
}

/// Encloses λmax of every symmetric matrix whose upper-triangle entries lie in `upper`
/// (row by row). Upper bound: λmax(M_c) for the midpoint matrix, proved by a congruence
/// (Vᵀ(tI − M_c)V strictly diagonally dominant with a positive diagonal in interval
/// arithmetic ⇒ tI − M_c ≻ 0 by Sylvester's law of inertia), plus ‖R‖₂ ≤ min(‖R‖_F, ‖R‖_∞)
/// for the radius matrix R (Weyl). Lower bound: the Rayleigh quotient of M_c's top
/// eigenvector over the interval matrix.
pub fn sym_lambda_max(upper: &[Interval], n: usize) -> Interval {
    if upper.iter().any(|v| !v.is_bounded()) {
        return Interval::ENTIRE;
    }
    let idx = |i: usize, j: usize| {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * n - i * (i + 1) / 2 + j
    };
    let entry = |i: usize, j: usize| upper[idx(i, j)];
    let mc = nalgebra::DMatrix::from_fn(n, n, |i, j| entry(i, j).mid());
    let eig = nalgebra::SymmetricEigen::new(mc.clone());
    let top = (0..n)
        .max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        .unwrap_or(0);
    let v: Vec<f64> = eig.eigenvectors.column(top).iter().copied().collect();
    // Lower: vᵀ S v / vᵀ v ≤ λmax(S) for every S in the box.
    let mut num = Interval::point(0.0);
    let mut den = Interval::point(0.0);
    for i in 0..n {
        den = den + Interval::point(v[i]) * Interval::point(v[i]);
        for j in 0..n {
            num = num + Interval::point(v[i]) * entry(i, j) * Interval::point(v[j]);
        }
    }
    let lower = (num / den).lo;
    // Upper: t ≥ λmax(M_c), then the radius.
    let t = prove_lambda_upper(&mc, &eig, eig.eigenvalues[top], n).unwrap_or_else(|| {
        (0..n)
            .map(|i| {
                let mut acc = Interval::point(mc[(i, i)]);
                for j in (0..n).filter(|&j| j != i) {
                    acc = acc + Interval::point(mc[(i, j)]).abs();
                }
                acc.hi
            })
            .fold(f64::NEG_INFINITY, f64::max)
    });
    let mut frob = Interval::point(0.0);
    let mut inf_norm = f64::NEG_INFINITY;
    for i in 0..n {
        let mut row = Interval::point(0.0);
        for j in 0..n {
            let e = entry(i, j);
            let m = Interval::point(mc[(i, j)]);
            let r = (e - m).abs().hi;
            frob = frob + Interval::point(r) * Interval::point(r);
            row = row + Interval::point(r);
        }
        inf_norm = inf_norm.max(row.hi);
    }
    let radius = frob.sqrt().hi.min(inf_norm);
    let upper_bound = (Interval::point(t) + Interval::point(radius)).hi;
    Interval::new(lower.min(upper_bound), upper_bound)
}

/// A float t with λmax(M) ≤ t proved, near the computed λ̂ (None when the proof fails).
fn prove_lambda_upper(
    m: &nalgebra::DMatrix<f64>,
    eig: &nalgebra::SymmetricEigen<f64, nalgebra::Dyn>,
    lambda: f64,
    n: usize,
) -> Option<f64> {
    let scale = m
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let vk = |i: usize, k: usize| Interval::point(eig.eigenvectors[(i, k)]);
    let mut eta = 16.0 * n as f64 * f64::EPSILON * scale;
    for _ in 0..4 {
        let t = lambda + eta;
        // A = tI − M (intervals), C = Vᵀ A V.
        let a = |i: usize, j: usize| {
            let mij = Interval::point(m[(i, j)]);
            if i == j {
                Interval::point(t) - mij
            } else {
                -mij
            }
        };
        let mut av = vec![Interval::point(0.0); n * n];
        for i in 0..n {
            for l in 0..n {
                let mut acc = Interval::point(0.0);
                for j in 0..n {
                    acc = acc + a(i, j) * vk(j, l);
                }
                av[i * n + l] = acc;
            }
        }
        let c = |k: usize, l: usize| {
            let mut acc = Interval::point(0.0);
            for i in 0..n {
                acc = acc + vk(i, k) * av[i * n + l];
            }
            acc
        };
        let dominant = (0..n).all(|k| {
            let mut off = Interval::point(0.0);
            for l in (0..n).filter(|&l| l != k) {
                off = off + c(k, l).abs();
            }
            c(k, k).lo > off.hi
        });
        if dominant {
            return Some(t);
        }
        eta *= 64.0;
    }
    None
}

/// The nonzero signs an interval's values can have: +1, −1 or [−1, 1] (at 0 the term
/// they multiply vanishes anyway).
fn nonzero_sign(v: Interval) -> Interval {
    if v.lo >= 0.0 {
        Interval::point(1.0)
    } else if v.hi <= 0.0 {
        Interval::point(-1.0)
    } else {
        Interval::new(-1.0, 1.0)
    }
}

fn is_exact_zero(v: Interval) -> bool {
    v.lo == 0.0 && v.hi == 0.0
}

/// Proves μ(d·a bᵀ) ≤ 0 for every a, b, d in the intervals, with no slack: the rank-one
/// measure factored so that structural zeros and strict signs settle it. μ1's column j is
/// |b_j d|·(s(b_j) s(d) a_j + Σ_{i≠j}|a_i|), μ∞ is μ1 of the transpose, μ2 is
/// (d bᵀa + |d|‖a‖‖b‖)/2, zero only when a ∥ −s(d) b (all 2×2 minors exactly 0). For
/// n = 1 the measure is the product itself and must be exactly 0.
fn rank_one_nonpositive(kind: NormKind, a: &[Interval], d: Interval, b: &[Interval]) -> bool {
    let n = a.len();
    if is_exact_zero(d)
        || a.iter().all(|&v| is_exact_zero(v))
        || b.iter().all(|&v| is_exact_zero(v))
    {
        return true;
    }
    if n == 1 {
        return is_exact_zero(a[0] * d * b[0]);
    }
    let sd = nonzero_sign(d);
    // Column sums of the matrix p qᵀ (μ1 of p qᵀ; μ∞ of a bᵀ is μ1 of b aᵀ).
    let columns = |p: &[Interval], q: &[Interval]| {
        (0..n).all(|j| {
            if is_exact_zero(q[j]) {
                return true;
            }
            let mut t = nonzero_sign(q[j]) * sd * p[j];
            for i in (0..n).filter(|&i| i != j) {
                t = t + p[i].abs();
            }
            t.hi <= 0.0
        })
    };
    match kind {
        NormKind::One => columns(a, b),
        NormKind::Inf => columns(b, a),
        NormKind::Two => {
            let parallel =
                (0..n).all(|i| (i + 1..n).all(|j| is_exact_zero(a[i] * b[j] - a[j] * b[i])));
            let mut dot = Interval::point(0.0);
            for i in 0..n {
                dot = dot + a[i] * b[i];
            }
            parallel && (sd * dot).hi <= 0.0
        }
    }
}

/// An enclosure of μ(d·a bᵀ) by interval evaluation of the measure's formula.
fn rank_one_measure(kind: NormKind, a: &[Interval], d: Interval, b: &[Interval]) -> Interval {
    let n = a.len();
    let m = |i: usize, j: usize| a[i] * d * b[j];
    if n == 1 {
        return m(0, 0);
    }
    match kind {
        NormKind::One | NormKind::Inf => {
            let col = kind == NormKind::One;
            let terms: Vec<Interval> = (0..n)
                .map(|j| {
                    let mut t = m(j, j);
                    for i in (0..n).filter(|&i| i != j) {
                        t = t + if col { m(i, j) } else { m(j, i) }.abs();
                    }
                    t
                })
                .collect();
            max_of(&terms)
        }
        NormKind::Two => {
            let (mut dot, mut aa, mut bb) = (
                Interval::point(0.0),
                Interval::point(0.0),
                Interval::point(0.0),
            );
            for i in 0..n {
                dot = dot + a[i] * b[i];
                aa = aa + a[i].powi(2);
                bb = bb + b[i].powi(2);
            }
            (d * dot + d.abs() * (aa * bb).sqrt()) * Interval::point(0.5)
        }
    }
}

/// W v for a vector of expressions (the jump direction in the certified norm).
pub(crate) fn weighted_vector(graph: &mut Graph, norm: &Norm, v: &[NodeId]) -> Vec<NodeId> {
    let n = v.len();
    if let Some(d) = norm.diagonal_weights() {
        return (0..n)
            .map(|i| {
                let w = graph.constant(d[i]);
                graph.mul(w, v[i])
            })
            .collect();
    }
    let Some((w, _)) = norm.weight() else {
        return v.to_vec();
    };
    (0..n)
        .map(|i| linear(graph, (0..n).map(|k| (w[i * n + k], v[k]))))
        .collect()
}

/// W⁻ᵀ b for a covector of expressions (∇H in the certified norm: W v bᵀ W⁻¹ = (Wv)(W⁻ᵀb)ᵀ).
fn weighted_covector(graph: &mut Graph, norm: &Norm, b: &[NodeId]) -> Vec<NodeId> {
    let n = b.len();
    if let Some(d) = norm.diagonal_weights() {
        return (0..n)
            .map(|j| {
                let w = graph.constant(d[j]);
                graph.div(b[j], w)
            })
            .collect();
    }
    if norm.weight().is_none() {
        return b.to_vec();
    }
    let wi = inverse_constants(graph, norm, n);
    (0..n)
        .map(|j| linear_nodes(graph, (0..n).map(|k| (wi[k * n + j], b[k]))))
        .collect()
}

/// Σ c_k e_k as an expression, zero coefficients skipped.
fn linear(graph: &mut Graph, terms: impl Iterator<Item = (f64, NodeId)>) -> NodeId {
    let nodes: Vec<(NodeId, NodeId)> = terms.map(|(c, e)| (graph.constant(c), e)).collect();
    linear_nodes(graph, nodes.into_iter())
}

/// Why a box was not certified (the first reason found, in this order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Obstacle {
    /// f, g, u± or H may be undefined somewhere on the box (a division by 0, a logarithm
    /// or square root of a negative number, a real power of a negative base, a pole).
    Undefined,
    /// F⁺, F⁻ or H may jump on the box (sign, atan2 across its cut): Theorem 3 needs them C¹.
    Jump,
    /// H may not be C¹ where the box meets Σ (two branches of the automatic H may tie there,
    /// or the active one has a |·| kink).
    NonsmoothSwitching,
    /// ∇H may vanish where the box meets Σ (0 must be a regular value of H).
    SingularSwitching,
    /// μ(g(u⁺ − u⁻)∇Hᵀ) = 0 on Σ could not be proved from the sign structure.
    Condition3,
    /// An upper bound of μ(∂F±/∂x) is above −c (a coarse box, or a true violation nearby).
    Margin,
}

impl Obstacle {
    /// Whether splitting the box cannot be expected to remove it (a structural cause at a
    /// point or surface inside the box, not a coarse bound).
    fn structural(self) -> bool {
        matches!(
            self,
            Self::Undefined | Self::Jump | Self::NonsmoothSwitching | Self::SingularSwitching
        )
    }

    /// A sentence for the certificate's notes.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Undefined => {
                "f, g, u± or H may be undefined there (division by 0, ln/sqrt of a negative number, a real power of a negative base, a pole)"
            }
            Self::Jump => {
                "F± or H may jump there (sign, atan2 across its cut): the theorem needs them C¹"
            }
            Self::NonsmoothSwitching => {
                "H may not be C¹ on Σ there (branches of μ tie, or a |·| kink of the active one)"
            }
            Self::SingularSwitching => "∇H may vanish on Σ there (0 must be a regular value of H)",
            Self::Condition3 => {
                "μ(g(u⁺ − u⁻)∇Hᵀ) = 0 on Σ is not provable there from the sign structure"
            }
            Self::Margin => "the bound on μ(∂F±/∂x) there is above −c",
        }
    }
}

/// Output ranges of the one enclosure that serves every box.
#[derive(Debug, Clone)]
struct Layout {
    /// H's branches (one for a typed H).
    h: std::ops::Range<usize>,
    /// Per H branch: ∇H_k (n), then W⁻ᵀ∇H_k (n).
    h_grad: Vec<std::ops::Range<usize>>,
    h_grad_weighted: Vec<std::ops::Range<usize>>,
    plus: MeasureForm,
    minus: MeasureForm,
    /// The jump g(u⁺ − u⁻) = d·a in the norm's coordinates: a (n) and, for one input, the
    /// scalar d = u⁺ − u⁻ (else d = 1).
    jump_dir: std::ops::Range<usize>,
    jump_scale: Option<usize>,
    /// Guards: F⁺ (n), then F⁻ (n).
    field_plus: std::ops::Range<usize>,
    field_minus: std::ops::Range<usize>,
}

/// The quantities a box is judged on, compiled once.
#[derive(Debug, Clone)]
pub struct Quantities {
    enc: Enclosure,
    layout: Layout,
    kind: NormKind,
    n: usize,
    /// c = c̄ − δ.
    rate: f64,
    cond2_by_construction: bool,
    notes: Vec<String>,
}

/// The judgement of one box.
#[derive(Debug, Clone, Copy)]
struct Judgement {
    /// Largest excess over a needed limit (≤ 0 when the box is certified; +∞ when a
    /// structural obstacle stands).
    excess: f64,
    /// Condition 1 or 2 provably fails on the whole box: which, and the proved lower bound
    /// of μ over it.
    fails_with: Option<(u8, f64)>,
    /// Why it is not certified.
    obstacle: Option<Obstacle>,
}

/// The max of several enclosures (of a measure's branches).
pub fn max_of(v: &[Interval]) -> Interval {
    v.iter()
        .copied()
        .reduce(Interval::max)
        .unwrap_or(Interval::ENTIRE)
}

/// The branch of H that is the only one that can reach 0 on the box, if there is one: then
/// H = H_k near Σ ∩ box (every other branch is < 0 on the box).
fn sole_branch_at_sigma(hb: &[Interval]) -> Option<usize> {
    let mut reaching = (0..hb.len()).filter(|&k| hb[k].hi >= 0.0);
    let k = reaching.next()?;
    reaching.next().is_none().then_some(k)
}

impl Quantities {
    /// Builds the measure expressions of F±, H and condition 3 for a system.
    pub fn new(sys: &System, delta: f64) -> Result<Self, CertifyError> {
        if !(delta.is_finite() && delta >= 0.0) {
            return Err(CertifyError::Delta(delta));
        }
        let rate = sys.c_bar - delta;
        if rate.is_nan() || rate <= 0.0 {
            return Err(CertifyError::Rate {
                c_bar: sys.c_bar,
                delta,
            });
        }
        let n = sys.n;
        let sym = sys.symbolic();
        let mut graph = sym.graph.clone();
        let norm = &sys.norm;
        let mut notes = Vec::new();
        let mut outputs: Vec<NodeId> = Vec::new();
        let mut h_branches = switching_branches(&mut graph, sys)?;
        // Identical branches (hash-consed to one node) are one branch, not a tie.
        let mut seen = std::collections::HashSet::new();
        h_branches.retain(|e| seen.insert(*e));
        let h = 0..h_branches.len();
        outputs.extend(&h_branches);
        let mut h_grad = Vec::new();
        let mut h_grad_weighted = Vec::new();
        for &e in &h_branches {
            let grad: Vec<NodeId> = (0..n).map(|k| graph.diff(e, k as u32)).collect();
            h_grad.push(outputs.len()..outputs.len() + n);
            outputs.extend(&grad);
            let w = weighted_covector(&mut graph, norm, &grad);
            h_grad_weighted.push(outputs.len()..outputs.len() + n);
            outputs.extend(w);
        }
        let plus = measure_form(&mut graph, norm, sym.jac_plus, n, &mut outputs);
        let minus = measure_form(&mut graph, norm, sym.jac_minus, n, &mut outputs);
        if matches!(plus, MeasureForm::Symmetric(_)) {
            notes.push(format!(
                "μ2 for n = {n}: λmax of the midpoint matrix proved by a congruence, plus Weyl's bound for the radius (sound, tight on small boxes)"
            ));
        }
        // The jump g(u⁺ − u⁻): for one input, d·(g column) so that d's sign factors out.
        let m = sym.u_plus.len();
        let (dir, scale): (Vec<NodeId>, Option<NodeId>) = if m == 1 {
            let col: Vec<NodeId> = (0..n).map(|r| sym.g[r][0]).collect();
            (col, Some(graph.sub(sym.u_plus[0], sym.u_minus[0])))
        } else {
            let jump = (0..n)
                .map(|r| {
                    let mut acc = graph.constant(0.0);
                    for k in 0..m {
                        let du = graph.sub(sym.u_plus[k], sym.u_minus[k]);
                        let t = graph.mul(sym.g[r][k], du);
                        acc = graph.add(acc, t);
                    }
                    acc
                })
                .collect();
            (jump, None)
        };
        let dir = weighted_vector(&mut graph, norm, &dir);
        let jump_dir = outputs.len()..outputs.len() + n;
        outputs.extend(dir);
        let jump_scale = scale.map(|d| {
            outputs.push(d);
            outputs.len() - 1
        });
        let cond2_by_construction = sym.switching.is_none() && sym.jac_minus == sym.jac_open;
        if cond2_by_construction {
            notes.push(
                "condition 2 holds by construction: H = μ(∂f/∂x) + c̄ and ∂F⁻/∂x = ∂f/∂x, so μ(∂F⁻/∂x) = H − c̄ ≤ −c̄ on S̄⁻".into(),
            );
        }
        if norm.is_weighted() && norm.diagonal_weights().is_none() {
            notes.push(
                "the weight is not diagonal: the norm certified is |x| = |W x| for W as a double matrix (for a metric P, the double Cholesky factor); W⁻¹ is enclosed rigorously".into(),
            );
        }
        notes.push(format!(
            "rate c = c̄ − δ = {} on conditions 1 and 2; condition 3 is proved exactly (no slack)",
            sys.c_bar - delta
        ));
        notes.push(
            "constants are the f64 values the parser read; libm functions are widened by 4 ulps"
                .into(),
        );
        let no = outputs.len();
        let guards: Vec<NodeId> = sym
            .field_plus
            .iter()
            .chain(sym.field_minus)
            .copied()
            .collect();
        let enc = Enclosure::with_guards(&mut graph, &outputs, &guards, n);
        Ok(Self {
            enc,
            layout: Layout {
                h,
                h_grad,
                h_grad_weighted,
                plus,
                minus,
                jump_dir,
                jump_scale,
                field_plus: no..no + n,
                field_minus: no + n..no + 2 * n,
            },
            kind: norm.kind,
            n,
            rate: sys.c_bar - delta,
            cond2_by_construction,
            notes,
        })
    }

    /// Whether condition 2 is implied by the definition of S⁻.
    pub fn cond2_by_construction(&self) -> bool {
        self.cond2_by_construction
    }

    /// The jump's direction a and scale d (d = [1, 1] for several inputs).
    fn jump(&self, e: &Enclosed) -> (Vec<Interval>, Interval) {
        let a = e.values[self.layout.jump_dir.clone()].to_vec();
        let d = self
            .layout
            .jump_scale
            .map_or(Interval::point(1.0), |k| e.values[k]);
        (a, d)
    }

    fn judge(&self, bx: &[Interval], e: &mut Enclosed, near_sigma: &mut Enclosed) -> Judgement {
        self.enc.enclose(bx, e);
        let l = &self.layout;
        let blocked = |o: Obstacle| Judgement {
            excess: f64::INFINITY,
            fails_with: None,
            obstacle: Some(o),
        };
        // H must be defined and continuous on every box: S̄± are read from its enclosure.
        match e.weakest(l.h.clone()) {
            Decoration::Undefined => return blocked(Obstacle::Undefined),
            Decoration::Defined => return blocked(Obstacle::Jump),
            Decoration::Continuous => {}
        }
        let hb = &e.values[l.h.clone()];
        let h = max_of(hb);
        let (meets_plus, meets_minus) = (h.hi >= 0.0, h.lo <= 0.0);
        // Where a side is met, its field must not jump and its Jacobian must be defined.
        for (meets, field, form) in [
            (meets_plus, &l.field_plus, &l.plus),
            (meets_minus, &l.field_minus, &l.minus),
        ] {
            if !meets {
                continue;
            }
            match e.weakest(field.clone()) {
                Decoration::Undefined => return blocked(Obstacle::Undefined),
                Decoration::Defined => return blocked(Obstacle::Jump),
                Decoration::Continuous => {}
            }
            if e.weakest(form.range()) == Decoration::Undefined {
                return blocked(Obstacle::Undefined);
            }
        }
        let limit = -self.rate;
        let mut excess = f64::NEG_INFINITY;
        let mut obstacle = None;
        let plus = l.plus.enclose(&e.values, self.n);
        let minus = l.minus.enclose(&e.values, self.n);
        if meets_plus {
            excess = excess.max(plus.hi - limit);
        }
        if meets_minus && !self.cond2_by_construction {
            excess = excess.max(minus.hi - limit);
        }
        if excess > 0.0 || excess.is_nan() {
            obstacle = Some(Obstacle::Margin);
        }
        let fails_with = if h.lo > 0.0 && plus.lo > limit {
            Some((1, plus.lo))
        } else if !self.cond2_by_construction && h.hi < 0.0 && minus.lo > limit {
            Some((2, minus.lo))
        } else {
            None
        };
        if meets_plus && meets_minus {
            // The box may meet Σ: H must be C¹ there with ∇H ≠ 0, and condition 3 exact.
            let Some(k) = sole_branch_at_sigma(hb) else {
                return blocked(Obstacle::NonsmoothSwitching);
            };
            let grad = l.h_grad[k].clone();
            if e.weakest(grad.clone()) != Decoration::Continuous {
                return blocked(Obstacle::NonsmoothSwitching);
            }
            if !e.values[grad].iter().any(|g| g.excludes_zero()) {
                return blocked(Obstacle::SingularSwitching);
            }
            // Condition 3 only matters on Σ ∩ box: judge it on the box narrowed to Σ by an
            // interval Newton step along an axis where ∂H_k/∂x_i ≠ 0 (none left: no Σ here).
            if let Some(sb) = self.narrow_to_sigma(bx, k, e, near_sigma) {
                self.enc.enclose(&sb, near_sigma);
                let ns = &*near_sigma;
                let b = &ns.values[l.h_grad_weighted[k].clone()];
                let (a, d) = self.jump(ns);
                let jump_range =
                    l.jump_dir.start..l.jump_dir.end + usize::from(l.jump_scale.is_some());
                if ns.weakest(jump_range) == Decoration::Undefined {
                    return blocked(Obstacle::Undefined);
                }
                if !rank_one_nonpositive(self.kind, &a, d, b) {
                    let ub = rank_one_measure(self.kind, &a, d, b).hi;
                    excess = excess.max(if ub > 0.0 { ub } else { f64::MIN_POSITIVE });
                    obstacle = obstacle.or(Some(Obstacle::Condition3));
                }
            }
        }
        if excess.is_nan() {
            excess = f64::INFINITY;
        }
        Judgement {
            excess,
            fails_with,
            obstacle: if excess <= 0.0 { None } else { obstacle },
        }
    }

    /// A box holding Σ ∩ `bx`, where H = H_k is C¹ with ∂H_k/∂x_i ≠ 0 for some i (checked
    /// by the caller): x_i is narrowed by interval Newton steps, x_i ∈ m − H_k(m, B)/∂_iH_k(B)
    /// (the mean-value theorem along x_i). None when the box provably misses Σ.
    fn narrow_to_sigma(
        &self,
        bx: &[Interval],
        k: usize,
        e: &Enclosed,
        work: &mut Enclosed,
    ) -> Option<Vec<Interval>> {
        let grad = &e.values[self.layout.h_grad[k].clone()];
        let i = (0..self.n)
            .filter(|&i| grad[i].excludes_zero())
            .max_by(|&p, &q| {
                // The axis along which H changes most over the box.
                let reach = |j: usize| grad[j].lo.abs().min(grad[j].hi.abs()) * bx[j].width();
                reach(p).total_cmp(&reach(q))
            })?;
        let mut sb = bx.to_vec();
        for _ in 0..2 {
            let m = sb[i].mid();
            let mut at_m = sb.clone();
            at_m[i] = Interval::point(m);
            self.enc.enclose(&at_m, work);
            if work.decorations[self.layout.h.start + k] == Decoration::Undefined {
                return Some(sb);
            }
            let hm = work.values[self.layout.h.start + k];
            let step = Interval::point(m) - hm / grad[i];
            sb[i] = sb[i].intersect(step)?;
            if sb[i].lo == sb[i].hi {
                break;
            }
        }
        Some(sb)
    }

    /// A proved violation of condition 1 or 2 at the point `x`, if there is one: the point
    /// is inside S⁺ (or S⁻), F± and the measure's expressions are continuous there (so the
    /// violation holds on a neighbourhood where the Jacobian is the true one).
    fn violation_at(&self, x: &[f64], e: &mut Enclosed) -> Option<Counterexample> {
        self.enc.at_point(x, e);
        let l = &self.layout;
        if e.weakest(l.h.clone()) != Decoration::Continuous {
            return None;
        }
        let h = max_of(&e.values[l.h.clone()]);
        let limit = -self.rate;
        let sides = [
            (1u8, h.lo > 0.0, &l.field_plus, &l.plus),
            (
                2u8,
                h.hi < 0.0 && !self.cond2_by_construction,
                &l.field_minus,
                &l.minus,
            ),
        ];
        for (condition, inside, field, form) in sides {
            if !inside
                || e.weakest(field.clone()) != Decoration::Continuous
                || e.weakest(form.range()) != Decoration::Continuous
            {
                continue;
            }
            let mu = form.enclose(&e.values, self.n);
            if mu.lo > limit {
                return Some(Counterexample {
                    x: x.to_vec(),
                    condition,
                    mu_lower: mu.lo,
                    limit,
                    h_residual: None,
                });
            }
        }
        None
    }

    /// H at a point (the midpoint of its enclosure).
    fn h_at(&self, x: &[f64], e: &mut Enclosed) -> f64 {
        self.enc.at_point(x, e);
        max_of(&e.values[self.layout.h.clone()]).mid()
    }

    /// A condition-3 violation on Σ inside the box: along each axis through the centre,
    /// where H changes sign, bisect to a bracket [a, b] of a few ulps; it is a proved
    /// counterexample when H is provably ≥ 0 at one end and ≤ 0 at the other and is C¹ on the
    /// bracket with one branch, and μ(g(u⁺ − u⁻)∇Hᵀ) > 0 on the whole bracket — so at
    /// the point of Σ inside it.
    fn sigma_violation(&self, bx: &[Interval], e: &mut Enclosed) -> Option<Counterexample> {
        let c: Vec<f64> = bx.iter().map(|i| i.mid()).collect();
        for i in 0..self.n {
            if bx[i].hi <= bx[i].lo {
                continue;
            }
            let (mut a, mut b) = (c.clone(), c.clone());
            a[i] = bx[i].lo;
            b[i] = bx[i].hi;
            let (mut ha, hb) = (self.h_at(&a, e), self.h_at(&b, e));
            if !(ha.is_finite() && hb.is_finite()) || (ha > 0.0) == (hb > 0.0) {
                continue;
            }
            let mut x = a.clone();
            for _ in 0..200 {
                x[i] = 0.5 * (a[i] + b[i]);
                if x[i] <= a[i] || x[i] >= b[i] {
                    break;
                }
                let hx = self.h_at(&x, e);
                if !hx.is_finite() {
                    break;
                }
                if (hx > 0.0) == (ha > 0.0) {
                    a[i] = x[i];
                    ha = hx;
                } else {
                    b[i] = x[i];
                }
            }
            // Near Σ, H's point enclosures straddle 0 (rounding): widen the bracket around
            // the located point until its ends have provably opposite signs.
            let (lo_end, hi_end) = (bx[i].lo, bx[i].hi);
            let centre = 0.5 * (a[i] + b[i]);
            let mut half = (b[i] - a[i])
                .abs()
                .max(f64::EPSILON * centre.abs().max(1e-300));
            for _ in 0..64 {
                let (mut pa, mut pb) = (a.clone(), b.clone());
                pa[i] = (centre - half).max(lo_end);
                pb[i] = (centre + half).min(hi_end);
                if let Some(cx) = self.proved_sigma_violation(&pa, &pb, i, e) {
                    return Some(cx);
                }
                if pa[i] <= lo_end && pb[i] >= hi_end {
                    break;
                }
                half *= 4.0;
            }
        }
        None
    }

    /// The proof of [`Self::sigma_violation`] on the bracket from `a` to `b` along axis `i`.
    fn proved_sigma_violation(
        &self,
        a: &[f64],
        b: &[f64],
        i: usize,
        e: &mut Enclosed,
    ) -> Option<Counterexample> {
        let l = &self.layout;
        self.enc.at_point(a, e);
        let ha = max_of(&e.values[l.h.clone()]);
        self.enc.at_point(b, e);
        let hb = max_of(&e.values[l.h.clone()]);
        // H ≥ 0 at one end and ≤ 0 at the other: Σ meets the closed bracket (H continuous).
        let opposite = (ha.lo >= 0.0 && hb.hi <= 0.0) || (ha.hi <= 0.0 && hb.lo >= 0.0);
        if !opposite {
            return None;
        }
        let bracket: Vec<Interval> = a
            .iter()
            .zip(b)
            .map(|(&p, &q)| Interval::new(p.min(q), p.max(q)))
            .collect();
        self.enc.over_box_plain(&bracket, e);
        // The system itself must be defined and continuous there: a counterexample is a
        // point of a system the theorem is about.
        let fields = l.field_plus.start..l.field_minus.end;
        if e.weakest(l.h.clone()) != Decoration::Continuous
            || e.weakest(fields) != Decoration::Continuous
        {
            return None;
        }
        let k = sole_branch_at_sigma(&e.values[l.h.clone()])?;
        if e.weakest(l.h_grad[k].clone()) != Decoration::Continuous {
            return None;
        }
        let bw = e.values[l.h_grad_weighted[k].clone()].to_vec();
        let (av, d) = self.jump(e);
        let mu = rank_one_measure(self.kind, &av, d, &bw);
        let violated = if self.n == 1 {
            mu.excludes_zero()
        } else {
            mu.lo > 0.0
        };
        if !violated {
            return None;
        }
        let mut x = a.to_vec();
        x[i] = 0.5 * (a[i] + b[i]);
        let h_residual = (ha.mid().abs()).max(hb.mid().abs());
        Some(Counterexample {
            x,
            condition: 3,
            mu_lower: if self.n == 1 {
                mu.lo.abs().min(mu.hi.abs())
            } else {
                mu.lo
            },
            limit: 0.0,
            h_residual: Some(h_residual),
        })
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
}

impl Certifier {
    /// Sets up a run over the scenario's box C_d.
    pub fn new(sys: &System, opts: CertifyOptions) -> Result<Self, CertifyError> {
        let region = sys.scenario.region_box();
        Self::over_box(sys, &region, opts)
    }

    /// Sets up a run over a given box (one `[lo, hi]` per state).
    pub fn over_box(
        sys: &System,
        region: &[[f64; 2]],
        opts: CertifyOptions,
    ) -> Result<Self, CertifyError> {
        for (i, r) in region.iter().enumerate() {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(CertifyError::Unbounded {
                    state: sys.scenario.states[i].clone(),
                    lo: r[0],
                    hi: r[1],
                });
            }
        }
        let q = Quantities::new(sys, opts.delta)?;
        let candidates = search_violations(sys, region, q.rate, q.cond2_by_construction);
        let axes: Vec<usize> = (0..sys.n)
            .filter(|&i| region[i][1] > region[i][0])
            .collect();
        let scale: Vec<f64> = (0..sys.n)
            .map(|i| (region[i][1] - region[i][0]).max(f64::MIN_POSITIVE))
            .collect();
        let bx: Vec<Interval> = region.iter().map(|r| Interval::new(r[0], r[1])).collect();
        Ok(Self {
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
        })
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
        // The local search's points first: a failing law is refuted at once.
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
        for _ in 0..max_boxes {
            if self.evaluated >= self.opts.max_boxes
                || self.started.elapsed().as_secs_f64() > self.opts.time_limit_secs
            {
                self.exhausted = !self.queue.is_empty();
                return true;
            }
            let Some(mut p) = self.queue.pop_front() else {
                return true;
            };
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
                continue;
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
                // Proved to fail on all of it (inside S⁺ or S⁻, F continuous, every matrix of
                // the Jacobian's enclosure — Clarke's at kinks — above the limit): a
                // counterexample even where no single point could be proved.
                self.leaf(&p, Verdict::Counterexample);
                if self.counterexample.is_none() {
                    self.counterexample = Some(Counterexample {
                        x: centre.clone(),
                        condition,
                        mu_lower,
                        limit: -self.q.rate,
                        h_residual: None,
                    });
                    if self.opts.stop_at_counterexample {
                        return true;
                    }
                }
                continue;
            }
            // A structural obstacle (a jump, an undefined point, a kink of H on Σ) does not
            // go away by splitting: stop once the box is small (2⁻¹⁰ of C_d per axis).
            let structural_floor = 10 * self.axes.len() as u32;
            let structural = j.obstacle.is_some_and(Obstacle::structural);
            // A box holding a proved violation on Σ is refined less (2⁻⁶ per axis): enough
            // to draw where Σ fails.
            let sigma_floor = 6 * self.axes.len() as u32;
            if p.depth >= self.opts.max_depth
                || self.axes.is_empty()
                || (structural && p.depth >= structural_floor)
                || (on_sigma && p.depth >= sigma_floor)
            {
                let v = if violated {
                    Verdict::Counterexample
                } else {
                    Verdict::Undecided
                };
                self.leaf(&p, v);
                continue;
            }
            // Try each axis; keep the split whose worse half is best.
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
                // A child that is settled (certified, or failing everywhere) scores best;
                // otherwise its excess says how far it is from being certified.
                let score = |j: &Judgement| {
                    if j.excess <= 0.0 || j.fails_with.is_some() {
                        f64::NEG_INFINITY
                    } else {
                        j.excess
                    }
                };
                let (ea, eb) = (score(&ja), score(&jb));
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
                    best = Some((
                        key,
                        Pending {
                            bx: a,
                            depth: p.depth + 1,
                            judgement: Some(ja),
                        },
                        Pending {
                            bx: b,
                            depth: p.depth + 1,
                            judgement: Some(jb),
                        },
                    ));
                }
            }
            match best {
                Some((_, a, b)) => {
                    self.queue.push_back(a);
                    self.queue.push_back(b);
                }
                None => self.leaf(&p, Verdict::Undecided),
            }
        }
        self.queue.is_empty()
    }

    /// Processes boxes for about `secs` seconds of wall time (the playground's frame slice);
    /// returns true when the run is over.
    pub fn step_for(&mut self, secs: f64) -> bool {
        let t0 = Instant::now();
        loop {
            if self.step(64) {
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
                notes
            },
            obstacles: self.obstacles.into_iter().collect(),
            boxes: self.leaves,
        }
    }
}

/// Where conditions 1 and 2 seem to fail: μ(∂F±/∂x) + c on a grid of ~4096 points of the
/// box, then a compass search (on the same side of Σ) from the six worst points, which finds
/// a maximum that lies between grid points. Returns the points where the excess is > 0,
/// worst first; the certifier proves them with intervals before it splits any box.
fn search_violations(
    sys: &System,
    region: &[[f64; 2]],
    rate: f64,
    cond2_by_construction: bool,
) -> Vec<Vec<f64>> {
    use crate::core::model::system::Loop;
    let n = sys.n;
    let sampled: Vec<usize> = (0..n).filter(|&i| region[i][1] > region[i][0]).collect();
    if sampled.is_empty() {
        return Vec::new();
    }
    let per = (4096f64.powf(1.0 / sampled.len() as f64).floor() as usize).max(2);
    let mut ev = sys.evaluator();
    let mut j = vec![0.0; n * n];
    // The excess on the side of x, and which side (+1 S⁺, −1 S⁻).
    let mut excess = |x: &[f64]| -> Option<(f64, i8)> {
        let h = ev.h_value(x);
        let (side, l) = if h > 0.0 {
            (1, Loop::Plus)
        } else if h < 0.0 && !cond2_by_construction {
            (-1, Loop::Minus)
        } else {
            return None;
        };
        ev.jacobian(l, x, &mut j);
        let v = sys.norm.mu(&j, n) + rate;
        v.is_finite().then_some((v, side))
    };
    let total = per.pow(sampled.len() as u32);
    let mut scored: Vec<(f64, i8, Vec<f64>)> = Vec::new();
    for idx in 0..total {
        let mut x: Vec<f64> = region.iter().map(|r| r[0]).collect();
        let mut rest = idx;
        for &i in &sampled {
            let k = rest % per;
            rest /= per;
            x[i] = region[i][0] + (region[i][1] - region[i][0]) * k as f64 / (per - 1) as f64;
        }
        if let Some((v, side)) = excess(&x) {
            scored.push((v, side, x));
        }
    }
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut found = Vec::new();
    for (mut best, side, mut x) in scored.into_iter().take(6) {
        let mut step: Vec<f64> = sampled
            .iter()
            .map(|&i| (region[i][1] - region[i][0]) / (per - 1) as f64)
            .collect();
        for _ in 0..400 {
            let mut improved = false;
            for (s, &i) in step.iter().zip(&sampled) {
                for dir in [1.0, -1.0] {
                    let mut y = x.clone();
                    y[i] = (x[i] + dir * s).clamp(region[i][0], region[i][1]);
                    if let Some((v, sd)) = excess(&y)
                        && sd == side
                        && v > best
                    {
                        (best, x, improved) = (v, y, true);
                    }
                }
            }
            if !improved {
                let mut small = true;
                for (s, &i) in step.iter_mut().zip(&sampled) {
                    *s *= 0.5;
                    small &= *s < 1e-13 * (region[i][1] - region[i][0]);
                }
                if small {
                    break;
                }
            }
        }
        if best > 0.0 {
            found.push((best, x));
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found.into_iter().map(|(_, x)| x).collect()
}

/// Certifies the conditions on the scenario's box C_d within the options' budget.
pub fn certify(sys: &System, opts: &CertifyOptions) -> Result<Certificate, CertifyError> {
    let mut c = Certifier::new(sys, opts.clone())?;
    while !c.step(4096) {}
    Ok(c.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::measure::mu_plain;
    use crate::core::model::scenario::Scenario;

    fn system(toml: &str) -> System {
        System::new(&Scenario::from_toml(toml).unwrap()).unwrap()
    }

    #[test]
    fn symbolic_branches_match_the_numeric_measure() {
        let sys = system(
            r#"
states = ["x1", "x2"]
f = ["-4*x1 + sin(x2)", "x1*x2 - 6*x2"]
"#,
        );
        for kind in [NormKind::One, NormKind::Two, NormKind::Inf] {
            let norm = Norm::plain(kind, 2);
            let sym = sys.symbolic();
            let mut g = sym.graph.clone();
            let (b, exact) = mu_branches(&mut g, &norm, sym.jac_open, 2);
            assert!(exact);
            for x in [[0.3, -1.2], [2.0, 0.5], [-1.0, 3.0]] {
                let j: Vec<f64> = sym.jac_open.iter().map(|&e| g.eval(e, &x)).collect();
                let sym_mu = b.iter().map(|&e| g.eval(e, &x)).fold(f64::MIN, f64::max);
                approx::assert_relative_eq!(sym_mu, mu_plain(kind, &j, 2), epsilon = 1e-12);
            }
        }
    }
}
