//! Certified verification of Theorem 3's conditions on the whole box C_d by interval
//! branch-and-bound.
//!
//! The measures are built as expressions — μ1 and μ∞ as the max over columns/rows of
//! `a_jj + Σ|a_ij|` of W A W⁻¹, μ2 for n ≤ 2 by its closed form, μ2 for n ≥ 3 by Gershgorin
//! on the symmetric part (an upper bound) — and evaluated over boxes with outward-rounded
//! interval arithmetic ([`super::interval`]). A box is *certified* when, everywhere in it,
//! μ(∂F⁺/∂x) ≤ −c where it may meet S̄⁺ (H ≥ 0 somewhere), μ(∂F⁻/∂x) ≤ −c where it may meet
//! S̄⁻, and, where it may meet Σ, μ(g(u⁺ − u⁻)∇Hᵀ) ≤ δ (for n ≥ 2 that measure of a rank-one
//! matrix is ≥ 0, so ≤ 0 is the paper's "= 0"). Here c = c̄ − δ. A box that fails is split
//! along the axis that lowers the worst excess most (each axis is tried); its centre is
//! tested first, with point intervals, so a *counterexample* is a point where the violation
//! is proved, not just observed in floating point (for condition 3, at a point bisection
//! puts on Σ to within rounding; its |H| is reported). Boxes left at the depth or time
//! budget are *undecided*.
//!
//! When H is the automatic μ(∂f/∂x) + c̄ and ∂F⁻/∂x is ∂f/∂x (u⁻ does not depend on x
//! through g u⁻, e.g. u⁻ = 0), condition 2 holds by the definition of S⁻ and is not
//! re-proved box by box; the certificate says so.
//!
//! Limits, stated in the certificate's notes: constants are the f64 values the parser read
//! (0.1 is the double nearest 0.1); a non-diagonal weight W uses its floating-point inverse,
//! and a metric P its floating-point Cholesky factor, so the norm certified is the one they
//! define.

use web_time::Instant;

use super::expr::{Graph, NodeId};
use super::interval::{Interval, IntervalProgram};
use super::measure::{Norm, NormKind};
use super::system::System;

/// Budgets and tolerances of a certification run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CertifyOptions {
    /// The certified rate is c̄ − δ; also the tolerance of condition 3.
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
    /// The limit it exceeds: −c for conditions 1 and 2, δ for condition 3.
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
    /// What was assumed or shown without boxes (condition 2 by construction, norm caveats).
    pub notes: Vec<String>,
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
                        let abs = graph.un(super::expr::Un::Abs, e);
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
                    let r = graph.un(super::expr::Un::Sqrt, r2);
                    (vec![graph.add(mean, r)], true)
                }
                _ => {
                    let branches = (0..n)
                        .map(|i| {
                            let mut acc = at(i, i);
                            for j in (0..n).filter(|&j| j != i) {
                                let s = sym(graph, i, j);
                                let abs = graph.un(super::expr::Un::Abs, s);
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
    let Some((w, wi)) = norm.weight() else {
        return a.to_vec();
    };
    // T = W A, then T W⁻¹.
    let lin = |graph: &mut Graph, terms: Vec<(f64, NodeId)>| -> NodeId {
        let mut acc = graph.constant(0.0);
        for (c, e) in terms {
            if c != 0.0 {
                let k = graph.constant(c);
                let t = graph.mul(k, e);
                acc = graph.add(acc, t);
            }
        }
        acc
    };
    let mut wa = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let terms = (0..n).map(|k| (w[i * n + k], a[k * n + j])).collect();
            wa.push(lin(graph, terms));
        }
    }
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let terms = (0..n).map(|k| (wi[k * n + j], wa[i * n + k])).collect();
            out.push(lin(graph, terms));
        }
    }
    out
}

/// Whether an expression uses a discontinuous function (sign, step).
fn contains_jump(graph: &Graph, root: NodeId) -> bool {
    use super::expr::{Node, Un};
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![root];
    while let Some(id) = stack.pop() {
        if !seen.insert(id) {
            continue;
        }
        match graph.node(id) {
            Node::Un(Un::Sign | Un::Step, _) => return true,
            Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
            Node::Bin(_, a, b) => {
                stack.push(a);
                stack.push(b);
            }
            Node::Const(_) | Node::Var(_) => {}
        }
    }
    false
}

/// Interval enclosures of a set of expressions over boxes: the natural extension
/// intersected with the mean-value form q(B) ⊆ q(c) + Σ ∂q/∂x_i(B) (B_i − c_i), which
/// removes most of the dependency effect on small boxes.
#[derive(Debug, Clone)]
pub struct Enclosure {
    /// Outputs, then ∂output/∂x_i for every output.
    program: IntervalProgram,
    /// Outputs only (for the centre and for points).
    centre: IntervalProgram,
    n_outputs: usize,
    /// Whether the mean-value form is valid for each output (Lipschitz: no sign/step).
    lipschitz: Vec<bool>,
    n: usize,
}

impl Enclosure {
    /// Compiles the outputs and their gradients (added to `graph`).
    pub fn new(graph: &mut Graph, outputs: &[NodeId], n: usize) -> Self {
        // The form needs a Lipschitz output (Lebourg's theorem with the interval of the
        // a.e. derivative covering Clarke's gradient); sign and step are not, so outputs
        // containing them keep the natural extension only.
        let lipschitz = outputs.iter().map(|&o| !contains_jump(graph, o)).collect();
        let centre = IntervalProgram::new(graph, outputs);
        let mut all = outputs.to_vec();
        for &o in outputs {
            for i in 0..n {
                all.push(graph.diff(o, i as u32));
            }
        }
        Self {
            program: IntervalProgram::new(graph, &all),
            centre,
            n_outputs: outputs.len(),
            lipschitz,
            n,
        }
    }

    /// Length of the `out` buffer [`Self::enclose`] needs (outputs first, then gradients).
    pub fn out_len(&self) -> usize {
        self.program.n_outputs()
    }

    /// Encloses every output over the box: the natural interval extension intersected with
    /// the mean-value form around the centre.
    pub fn enclose(&self, bx: &[Interval], regs: &mut Vec<Interval>, out: &mut [Interval]) {
        self.program.eval(bx, regs, out);
        let n = self.n;
        let c: Vec<f64> = bx.iter().map(|i| i.mid()).collect();
        let cb: Vec<Interval> = c.iter().map(|&v| Interval::point(v)).collect();
        let offsets: Vec<Interval> = bx.iter().zip(&cb).map(|(b, c)| *b - *c).collect();
        let mut at_c = vec![Interval::ENTIRE; self.n_outputs];
        let mut regs_c = Vec::new();
        self.centre.eval(&cb, &mut regs_c, &mut at_c);
        for k in (0..self.n_outputs).filter(|&k| self.lipschitz[k]) {
            let mut mv = at_c[k];
            for i in 0..n {
                if offsets[i].lo == 0.0 && offsets[i].hi == 0.0 {
                    continue;
                }
                mv = mv + out[self.n_outputs + k * n + i] * offsets[i];
            }
            if let Some(both) = out[k].intersect(mv) {
                out[k] = both;
            }
        }
    }

    /// Encloses the outputs at a point (rounding only).
    pub fn at_point(&self, x: &[f64], regs: &mut Vec<Interval>, out: &mut [Interval]) {
        let bx: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
        self.centre.eval(&bx, regs, out);
    }
}

/// Output ranges of the one interval program that serves every box.
#[derive(Debug, Clone)]
struct Layout {
    h: std::ops::Range<usize>,
    plus: std::ops::Range<usize>,
    minus: std::ops::Range<usize>,
    /// Per H branch, the branches of μ(g(u⁺ − u⁻)∇H_kᵀ).
    cond3: Vec<std::ops::Range<usize>>,
}

/// The quantities a box is judged on, compiled once.
#[derive(Debug, Clone)]
pub struct Quantities {
    enc: Enclosure,
    layout: Layout,
    n: usize,
    /// c = c̄ − δ.
    rate: f64,
    delta: f64,
    cond2_by_construction: bool,
    notes: Vec<String>,
}

/// The judgement of one box.
#[derive(Debug, Clone, Copy)]
struct Judgement {
    /// Largest excess over a needed limit (≤ 0 when the box is certified).
    excess: f64,
    /// Condition 1 or 2 provably fails on the whole box.
    fails_everywhere: bool,
}

/// The max of several enclosures (of a measure's branches).
pub fn max_of(v: &[Interval]) -> Interval {
    v.iter()
        .copied()
        .reduce(Interval::max)
        .unwrap_or(Interval::ENTIRE)
}

impl Quantities {
    /// Builds the measure expressions of F±, H and condition 3 for a system.
    pub fn new(sys: &System, delta: f64) -> Result<Self, CertifyError> {
        if !(delta.is_finite() && delta >= 0.0) {
            return Err(CertifyError::Delta(delta));
        }
        let n = sys.n;
        let sym = sys.symbolic();
        let mut graph = sym.graph.clone();
        let norm = &sys.norm;
        let mut notes = Vec::new();
        let mut outputs: Vec<NodeId> = Vec::new();
        // H and its branches with their gradients.
        let h_branches = switching_branches(&mut graph, sys)?;
        // For a typed H these are the gradient nodes the system already holds (diff is
        // memoised in the graph).
        let h_grads: Vec<Vec<NodeId>> = h_branches
            .iter()
            .map(|&e| (0..n).map(|k| graph.diff(e, k as u32)).collect())
            .collect();
        let h = 0..h_branches.len();
        outputs.extend(&h_branches);
        let (plus_b, exact_plus) = mu_branches(&mut graph, norm, sym.jac_plus, n);
        let plus = outputs.len()..outputs.len() + plus_b.len();
        outputs.extend(&plus_b);
        let (minus_b, exact_minus) = mu_branches(&mut graph, norm, sym.jac_minus, n);
        let minus = outputs.len()..outputs.len() + minus_b.len();
        outputs.extend(&minus_b);
        if !(exact_plus && exact_minus) {
            notes.push(format!(
                "μ2 for n = {n} is bounded by Gershgorin discs of the symmetric part: sound, but it may leave boxes undecided"
            ));
        }
        // g (u⁺ − u⁻), built directly so that f does not appear twice.
        let m = sym.u_plus.len();
        let jump: Vec<NodeId> = (0..n)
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
        let mut cond3 = Vec::new();
        for grad in &h_grads {
            let mat: Vec<NodeId> = (0..n * n)
                .map(|idx| graph.mul(jump[idx / n], grad[idx % n]))
                .collect();
            let (b, _) = mu_branches(&mut graph, norm, &mat, n);
            cond3.push(outputs.len()..outputs.len() + b.len());
            outputs.extend(&b);
        }
        let cond2_by_construction = sym.switching.is_none() && sym.jac_minus == sym.jac_open;
        if cond2_by_construction {
            notes.push(
                "condition 2 holds by construction: H = μ(∂f/∂x) + c̄ and ∂F⁻/∂x = ∂f/∂x, so μ(∂F⁻/∂x) = H − c̄ ≤ −c̄ on S̄⁻".into(),
            );
        }
        if norm.is_weighted() && norm.diagonal_weights().is_none() {
            notes.push(
                "the weight is not diagonal: W⁻¹ (or the Cholesky factor of P) is the floating-point one, so the certified norm is the one it defines".into(),
            );
        }
        notes.push("constants are the f64 values the parser read".into());
        let enc = Enclosure::new(&mut graph, &outputs, n);
        Ok(Self {
            enc,
            layout: Layout {
                h,
                plus,
                minus,
                cond3,
            },
            n,
            rate: sys.c_bar - delta,
            delta,
            cond2_by_construction,
            notes,
        })
    }

    /// Whether condition 2 is implied by the definition of S⁻.
    pub fn cond2_by_construction(&self) -> bool {
        self.cond2_by_construction
    }

    fn judge(&self, bx: &[Interval], regs: &mut Vec<Interval>, out: &mut [Interval]) -> Judgement {
        self.enc.enclose(bx, regs, out);
        let l = &self.layout;
        let hb = &out[l.h.clone()];
        let h = max_of(hb);
        let limit = -self.rate;
        let mut excess = f64::NEG_INFINITY;
        let plus = max_of(&out[l.plus.clone()]);
        let minus = max_of(&out[l.minus.clone()]);
        if h.hi >= 0.0 {
            excess = excess.max(plus.hi - limit);
        }
        if h.lo <= 0.0 && !self.cond2_by_construction {
            excess = excess.max(minus.hi - limit);
        }
        let fails_everywhere = (h.lo > 0.0 && plus.lo > limit)
            || (!self.cond2_by_construction && h.hi < 0.0 && minus.lo > limit);
        if h.lo <= 0.0 && h.hi >= 0.0 {
            for (k, r) in l.cond3.iter().enumerate() {
                let hk = hb[k];
                // Branch k can be the active one on Σ ∩ box only if it can be 0 and be the max.
                if !(hk.contains(0.0) && hk.hi >= h.lo) {
                    continue;
                }
                let v = max_of(&out[r.clone()]);
                excess = excess.max(v.hi - self.delta);
                if self.n == 1 {
                    excess = excess.max(-self.delta - v.lo);
                }
            }
        }
        if excess.is_nan() {
            excess = f64::INFINITY;
        }
        Judgement {
            excess,
            fails_everywhere,
        }
    }

    /// A proved violation of condition 1 or 2 at the point `x`, if there is one.
    fn violation_at(
        &self,
        x: &[f64],
        regs: &mut Vec<Interval>,
        out: &mut [Interval],
    ) -> Option<Counterexample> {
        self.enc.at_point(x, regs, out);
        let l = &self.layout;
        let h = max_of(&out[l.h.clone()]);
        let limit = -self.rate;
        let plus = max_of(&out[l.plus.clone()]);
        if h.lo > 0.0 && plus.lo > limit {
            return Some(Counterexample {
                x: x.to_vec(),
                condition: 1,
                mu_lower: plus.lo,
                limit,
                h_residual: None,
            });
        }
        let minus = max_of(&out[l.minus.clone()]);
        if !self.cond2_by_construction && h.hi < 0.0 && minus.lo > limit {
            return Some(Counterexample {
                x: x.to_vec(),
                condition: 2,
                mu_lower: minus.lo,
                limit,
                h_residual: None,
            });
        }
        None
    }

    /// H at a point (the midpoint of its enclosure).
    fn h_at(&self, x: &[f64], regs: &mut Vec<Interval>, out: &mut [Interval]) -> f64 {
        self.enc.at_point(x, regs, out);
        max_of(&out[self.layout.h.clone()]).mid()
    }

    /// A condition-3 violation on Σ inside the box: along each axis through the centre,
    /// where H changes sign, bisect to Σ and evaluate μ(g(u⁺ − u⁻)∇H_kᵀ) for the active
    /// branch k there with point intervals.
    fn sigma_violation(
        &self,
        bx: &[Interval],
        regs: &mut Vec<Interval>,
        out: &mut [Interval],
    ) -> Option<Counterexample> {
        let c: Vec<f64> = bx.iter().map(|i| i.mid()).collect();
        for i in 0..self.n {
            if bx[i].hi <= bx[i].lo {
                continue;
            }
            let (mut a, mut b) = (c.clone(), c.clone());
            a[i] = bx[i].lo;
            b[i] = bx[i].hi;
            let (mut ha, hb) = (self.h_at(&a, regs, out), self.h_at(&b, regs, out));
            if !(ha.is_finite() && hb.is_finite()) || (ha > 0.0) == (hb > 0.0) {
                continue;
            }
            let mut x = a.clone();
            let mut hx = ha;
            for _ in 0..200 {
                x[i] = 0.5 * (a[i] + b[i]);
                hx = self.h_at(&x, regs, out);
                if hx == 0.0 || b[i] - a[i] <= f64::EPSILON * x[i].abs().max(1e-300) {
                    break;
                }
                if (hx > 0.0) == (ha > 0.0) {
                    a[i] = x[i];
                    ha = hx;
                } else {
                    b[i] = x[i];
                }
            }
            self.enc.at_point(&x, regs, out);
            let l = &self.layout;
            let hb_all = &out[l.h.clone()];
            // The active branch: the largest H branch at the point.
            let k =
                (0..hb_all.len()).max_by(|&p, &q| hb_all[p].mid().total_cmp(&hb_all[q].mid()))?;
            let v = max_of(&out[l.cond3[k].clone()]);
            if v.lo > self.delta {
                return Some(Counterexample {
                    x,
                    condition: 3,
                    mu_lower: v.lo,
                    limit: self.delta,
                    h_residual: Some(hx.abs()),
                });
            }
        }
        None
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
    regs: Vec<Interval>,
    out: Vec<Interval>,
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
        let axes: Vec<usize> = (0..sys.n)
            .filter(|&i| region[i][1] > region[i][0])
            .collect();
        let scale: Vec<f64> = (0..sys.n)
            .map(|i| (region[i][1] - region[i][0]).max(f64::MIN_POSITIVE))
            .collect();
        let bx: Vec<Interval> = region.iter().map(|r| Interval::new(r[0], r[1])).collect();
        let n_out = q.enc.out_len();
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
            regs: Vec::new(),
            out: vec![Interval::ENTIRE; n_out],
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
                    self.q.judge(&p.bx, &mut self.regs, &mut self.out)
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
                .violation_at(&centre, &mut self.regs, &mut self.out)
                .or_else(|| self.q.sigma_violation(&p.bx, &mut self.regs, &mut self.out));
            let violated = violation.is_some();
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
            if j.fails_everywhere {
                // Proved to fail on all of it: no point in splitting.
                self.leaf(&p, Verdict::Counterexample);
                continue;
            }
            if p.depth >= self.opts.max_depth || self.axes.is_empty() {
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
                let ja = self.q.judge(&a, &mut self.regs, &mut self.out);
                let jb = self.q.judge(&b, &mut self.regs, &mut self.out);
                // A child that is settled (certified, or failing everywhere) scores best;
                // otherwise its excess says how far it is from being certified.
                let score = |j: &Judgement| {
                    if j.excess <= 0.0 || j.fails_everywhere {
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
        let verdict = if self.counterexample.is_some() {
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
            notes: self.q.notes.clone(),
            boxes: self.leaves,
        }
    }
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
    use crate::core::measure::mu_plain;
    use crate::core::scenario::Scenario;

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
