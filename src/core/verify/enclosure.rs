//! Interval enclosures over boxes: the [`Enclosure`] of a set of expressions (natural
//! extension ∩ mean-value form, with decorations), how a measure is enclosed from its
//! outputs (`MeasureForm`), H from its outputs (the max of branches, or λmax + c̄:
//! `HEnclosure`), and λmax of an interval symmetric matrix (`sym_lambda_max`: the
//! midpoint's λmax proved by a congruence plus Weyl's bound, a Rayleigh quotient below).

use super::measure_expressions::{SwitchingForm, mu_branches, symmetric_entry, transformed};
use crate::core::expr::interval::{Decoration, Interval, IntervalProgram, Registers};
use crate::core::expr::{Graph, NodeId};
use crate::core::model::measure::{Norm, NormKind};

/// The max of several enclosures (of a measure's branches).
pub(crate) fn max_of(v: &[Interval]) -> Interval {
    v.iter()
        .copied()
        .reduce(Interval::max)
        .unwrap_or(Interval::ENTIRE)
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
    pub(crate) fn weakest(&self, r: std::ops::Range<usize>) -> Decoration {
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
    pub(crate) fn with_guards(
        graph: &mut Graph,
        outputs: &[NodeId],
        guards: &[NodeId],
        n: usize,
    ) -> Self {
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
            // The form needs the gradient in every coordinate of the box.
            if d == Decoration::Continuous
                && gradient_defined
                && dec_c[k] != Decoration::Undefined
                && bx.len() == n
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

    /// The enclosure of ∂output/∂x_i (i < n) over the box of the last [`Self::enclose`]
    /// (not filled by [`Self::at_point`] or [`Self::over_box_plain`]).
    pub(crate) fn gradient<'a>(&self, e: &'a Enclosed, output: usize) -> &'a [Interval] {
        let start = self.n_outputs + output * self.n;
        &e.all[start..start + self.n]
    }

    /// The weakest decoration of the gradients of a range of outputs over the box of the
    /// last [`Self::enclose`]: Continuous says those outputs are C¹ there.
    pub(crate) fn gradient_decoration(
        &self,
        e: &Enclosed,
        outputs: std::ops::Range<usize>,
    ) -> Decoration {
        let start = self.n_outputs + outputs.start * self.n;
        let end = self.n_outputs + outputs.end * self.n;
        e.all_decorations[start..end]
            .iter()
            .copied()
            .min()
            .unwrap_or(Decoration::Continuous)
    }

    /// Encloses the outputs and guards at a point (rounding only).
    pub(crate) fn at_point(&self, x: &[f64], e: &mut Enclosed) {
        let bx: Vec<Interval> = x.iter().map(|&v| Interval::point(v)).collect();
        self.over_box_plain(&bx, e);
    }

    /// The natural extension of outputs and guards over a (small) box, no gradients.
    pub(crate) fn over_box_plain(&self, bx: &[Interval], e: &mut Enclosed) {
        let len = self.n_outputs + self.n_guards;
        e.values.resize(len, Interval::ENTIRE);
        e.decorations.resize(len, Decoration::Undefined);
        self.centre
            .eval_decorated(bx, &mut e.regs, &mut e.values, &mut e.decorations);
    }
}

/// Where the switching function's outputs lie among an [`Enclosure`]'s and how H is
/// enclosed from their values: the max of branches, or λmax + c̄ of an interval symmetric
/// matrix (the automatic μ2 H for n ≥ 3).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum HEnclosure {
    /// H = max of these outputs.
    Branches(std::ops::Range<usize>),
    /// H = λmax(S) + c̄; these outputs are S's upper triangle, row by row.
    Eigenvalue {
        /// The outputs of S's upper triangle.
        upper: std::ops::Range<usize>,
        /// The constant added to λmax.
        c_bar: f64,
        /// The matrix's size.
        n: usize,
    },
}

impl HEnclosure {
    /// Appends the outputs of a [`SwitchingForm`] (identical branches, hash-consed to one
    /// node, once) and says where they are.
    pub fn push(form: SwitchingForm, n: usize, outputs: &mut Vec<NodeId>) -> Self {
        let start = outputs.len();
        match form {
            SwitchingForm::Branches(mut b) => {
                let mut seen = std::collections::HashSet::new();
                b.retain(|e| seen.insert(*e));
                outputs.extend(b);
                Self::Branches(start..outputs.len())
            }
            SwitchingForm::Eigenvalue { upper, c_bar } => {
                outputs.extend(upper);
                Self::Eigenvalue {
                    upper: start..outputs.len(),
                    c_bar,
                    n,
                }
            }
        }
    }

    /// The outputs H is read from (their decorations are H's).
    pub fn range(&self) -> std::ops::Range<usize> {
        match self {
            Self::Branches(r) | Self::Eigenvalue { upper: r, .. } => r.clone(),
        }
    }

    /// Encloses H over the box the outputs' `values` were enclosed on, valid at every point
    /// of it: for the eigenvalue form both ends of [`sym_lambda_max`] hold for every matrix
    /// of the interval matrix (above, a proved bound of the midpoint's λmax plus Weyl's
    /// bound; below, a fixed vector's Rayleigh quotient), so H.lo > 0 proves H > 0 on all
    /// of the box.
    pub fn enclose(&self, values: &[Interval]) -> Interval {
        match self {
            Self::Branches(r) => max_of(&values[r.clone()]),
            Self::Eigenvalue { upper, c_bar, n } => {
                sym_lambda_max(&values[upper.clone()], *n) + Interval::point(*c_bar)
            }
        }
    }
}

/// How the measure of a matrix of expressions is enclosed over a box.
#[derive(Debug, Clone)]
pub(super) enum MeasureForm {
    /// μ is the max of these outputs (exact: μ1, μ∞, μ2 for n ≤ 2).
    Branches(std::ops::Range<usize>),
    /// μ2 for n ≥ 3: these outputs are the upper triangle, row by row, of the symmetric
    /// part of W A W⁻¹; λmax is bounded by [`sym_lambda_max`].
    Symmetric(std::ops::Range<usize>),
}

impl MeasureForm {
    pub(super) fn range(&self) -> std::ops::Range<usize> {
        match self {
            Self::Branches(r) | Self::Symmetric(r) => r.clone(),
        }
    }

    pub(super) fn enclose(&self, v: &[Interval], n: usize) -> Interval {
        match self {
            Self::Branches(r) => max_of(&v[r.clone()]),
            Self::Symmetric(r) => sym_lambda_max(&v[r.clone()], n),
        }
    }
}

/// The outputs for μ(A) of a matrix of expressions in the certificate's norm.
pub(super) fn measure_form(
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
                outputs.push(symmetric_entry(graph, &t, n, half, i, j));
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
/// eigenvector over the interval matrix, vᵀSv/vᵀv ≤ λmax(S) for every S of it (so the
/// lower end bounds λmax below at every point of the box the entries were enclosed on, not
/// only somewhere in it).
pub(crate) fn sym_lambda_max(upper: &[Interval], n: usize) -> Interval {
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

/// `bx` narrowed to where a C¹ function h may take a value in `band`, by two interval
/// Newton steps along the axis where h changes most (∂h/∂x_i ∈ `grad[i]` on `bx`, bounded
/// away from 0): x_i ∈ m + (band − h(m, B))/∂_ih(B), the mean-value theorem along x_i.
/// `h_at` encloses h on a box (None where it may be undefined: the box is kept as it is).
/// None when no axis has a gradient bounded away from 0, or when h provably misses `band`
/// on the box — callers tell the two apart by checking the gradient first.
pub(super) fn narrow_to_level(
    bx: &[Interval],
    grad: &[Interval],
    band: Interval,
    mut h_at: impl FnMut(&[Interval]) -> Option<Interval>,
) -> Option<Vec<Interval>> {
    let reach = |j: usize| grad[j].lo.abs().min(grad[j].hi.abs()) * bx[j].width();
    let i = (0..grad.len().min(bx.len()))
        .filter(|&j| grad[j].excludes_zero())
        .max_by(|&p, &q| reach(p).total_cmp(&reach(q)))?;
    let mut sb = bx.to_vec();
    for _ in 0..2 {
        let m = sb[i].mid();
        let mut at_m = sb.clone();
        at_m[i] = Interval::point(m);
        let Some(hm) = h_at(&at_m) else {
            return Some(sb);
        };
        let step = Interval::point(m) + (band - hm) / grad[i];
        sb[i] = sb[i].intersect(step)?;
        if sb[i].lo == sb[i].hi {
            break;
        }
    }
    Some(sb)
}
