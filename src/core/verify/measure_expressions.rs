//! The measures as expressions: μ1, μ∞ as the max over columns/rows of `a_jj + Σ|a_ij|`
//! of W A W⁻¹, μ2 by its closed form for n ≤ 2 (Gershgorin's bound beyond), the automatic
//! H's branches, and vectors and covectors in the weighted norm's coordinates. A non-diagonal
//! weight's inverse enters as constants that enclose the exact inverse of the float W.

use super::error::CertifyError;
use crate::core::expr::interval::Interval;
use crate::core::expr::{Graph, NodeId, Un};
use crate::core::model::measure::{Norm, NormKind};
use crate::core::model::system::System;

/// The branches of μ(A) as expressions, μ = max over them; `exact` is false when the max
/// is only an upper bound (Gershgorin for μ2, n ≥ 3).
pub(crate) fn mu_branches(
    graph: &mut Graph,
    norm: &Norm,
    a: &[NodeId],
    n: usize,
) -> (Vec<NodeId>, bool) {
    let t = transformed(graph, norm, a, n);
    let at = |i: usize, j: usize| t[i * n + j];
    match norm.kind {
        NormKind::One | NormKind::Inf => {
            let col = norm.kind == NormKind::One;
            let branches = (0..n)
                .map(|j| {
                    disc_end(
                        graph,
                        n,
                        j,
                        at(j, j),
                        |_, i| {
                            if col { at(i, j) } else { at(j, i) }
                        },
                    )
                })
                .collect();
            (branches, true)
        }
        NormKind::Two => {
            let half = graph.constant(0.5);
            match n {
                1 => (vec![at(0, 0)], true),
                2 => {
                    let (a, c) = (at(0, 0), at(1, 1));
                    let b = symmetric_entry(graph, &t, n, half, 0, 1);
                    let sum = graph.add(a, c);
                    let mean = graph.mul(half, sum);
                    let diff = graph.sub(a, c);
                    let hd = graph.mul(half, diff);
                    let hd2 = graph.powi(hd, 2);
                    let b2 = graph.powi(b, 2);
                    let r2 = graph.add(hd2, b2);
                    let r = graph.un(Un::Sqrt, r2);
                    (vec![graph.add(mean, r)], true)
                }
                _ => {
                    let branches = (0..n)
                        .map(|i| {
                            disc_end(graph, n, i, at(i, i), |graph, j| {
                                symmetric_entry(graph, &t, n, half, i, j)
                            })
                        })
                        .collect();
                    (branches, false)
                }
            }
        }
    }
}

/// d + Σ_{k≠i} |e_k| for the diagonal entry d of row (or column) i: the right end of a
/// Gershgorin disc, which for μ1's columns and μ∞'s rows is the measure's branch itself.
fn disc_end(
    graph: &mut Graph,
    n: usize,
    i: usize,
    diag: NodeId,
    mut off: impl FnMut(&mut Graph, usize) -> NodeId,
) -> NodeId {
    let mut acc = diag;
    for k in (0..n).filter(|&k| k != i) {
        let e = off(graph, k);
        let abs = graph.un(Un::Abs, e);
        acc = graph.add(acc, abs);
    }
    acc
}

/// Entry (i, j) of the symmetric part (T + Tᵀ)/2 of an n×n matrix of expressions (`half`
/// is the constant 0.5).
pub(super) fn symmetric_entry(
    graph: &mut Graph,
    t: &[NodeId],
    n: usize,
    half: NodeId,
    i: usize,
    j: usize,
) -> NodeId {
    if i == j {
        t[i * n + i]
    } else {
        let s = graph.add(t[i * n + j], t[j * n + i]);
        graph.mul(half, s)
    }
}

/// The switching function H as expressions.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum SwitchingForm {
    /// H = max over these expressions: the typed H alone, or the branches of an exact
    /// measure (μ1, μ∞, μ2 for n ≤ 2) of ∂f/∂x plus c̄.
    Branches(Vec<NodeId>),
    /// The automatic H for the 2-norm with n ≥ 3: H = λmax(S) + c̄ for S the symmetric part
    /// of W (∂f/∂x) W⁻¹, given as its upper triangle row by row (no closed form; enclosed
    /// by eigenvalue bounds, see [`super::enclosure::HEnclosure`]).
    Eigenvalue {
        /// S_ij for i ≤ j, row by row.
        upper: Vec<NodeId>,
        /// The constant c̄ added to λmax.
        c_bar: f64,
    },
}

/// H as expressions: the typed H, the branches of an exact μ(∂f/∂x) + c̄, or the symmetric
/// part whose λmax + c̄ is the automatic μ2 H for n ≥ 3. `graph` is a clone of the system's.
pub(crate) fn switching_form(graph: &mut Graph, sys: &System) -> SwitchingForm {
    let sym = sys.symbolic();
    let n = sys.n;
    match sym.switching {
        Some((h, _)) => SwitchingForm::Branches(vec![h]),
        None if sys.norm.kind == NormKind::Two && n >= 3 => {
            let t = transformed(graph, &sys.norm, sym.jac_open, n);
            let half = graph.constant(0.5);
            let mut upper = Vec::with_capacity(n * (n + 1) / 2);
            for i in 0..n {
                for j in i..n {
                    upper.push(symmetric_entry(graph, &t, n, half, i, j));
                }
            }
            SwitchingForm::Eigenvalue {
                upper,
                c_bar: sys.c_bar(),
            }
        }
        None => {
            let (mut b, exact) = mu_branches(graph, &sys.norm, sym.jac_open, n);
            debug_assert!(exact, "only μ2 for n ≥ 3 is inexact");
            let cb = graph.constant(sys.c_bar());
            for e in &mut b {
                *e = graph.add(*e, cb);
            }
            SwitchingForm::Branches(b)
        }
    }
}

/// H as expressions, H = max over them: the branches of μ(∂f/∂x) + c̄ for the automatic H
/// (exact measures only), or the typed H alone. `graph` is a clone of the system's. The
/// automatic μ2 H for n ≥ 3 is no max of expressions: [`CertifyError::AutoH2`] (its
/// enclosure is [`switching_form`]'s [`SwitchingForm::Eigenvalue`]).
pub(crate) fn switching_branches(
    graph: &mut Graph,
    sys: &System,
) -> Result<Vec<NodeId>, CertifyError> {
    match switching_form(graph, sys) {
        SwitchingForm::Branches(b) => Ok(b),
        SwitchingForm::Eigenvalue { .. } => Err(CertifyError::AutoH2(sys.n)),
    }
}

/// How a covector b is carried into the norm's coordinates, W⁻ᵀ b, with intervals (the
/// numeric twin of `weighted_covector`, which builds it as expressions).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum CovectorMap {
    /// No weight.
    Identity,
    /// W = diag(w): b_j / w_j.
    Diagonal(Vec<f64>),
    /// An enclosure of the exact W⁻¹ of the float W, row by row (exact zeros kept).
    Full(Vec<Interval>),
}

impl CovectorMap {
    /// The map of the system's norm.
    pub fn new(norm: &Norm, n: usize) -> Self {
        if let Some(d) = norm.diagonal_weights() {
            return Self::Diagonal(d.to_vec());
        }
        if norm.weight().is_none() {
            return Self::Identity;
        }
        let mut g = Graph::new();
        let wi = inverse_constants(&mut g, norm, n)
            .into_iter()
            .map(|c| g.const_enclosure(c).unwrap_or(Interval::ENTIRE))
            .collect();
        Self::Full(wi)
    }

    /// W⁻ᵀ b: (W⁻ᵀ b)_j = Σ_k (W⁻¹)_kj b_k.
    pub fn apply(&self, b: &[Interval]) -> Vec<Interval> {
        let n = b.len();
        match self {
            Self::Identity => b.to_vec(),
            Self::Diagonal(d) => b
                .iter()
                .zip(d)
                .map(|(&bj, &w)| bj / Interval::point(w))
                .collect(),
            Self::Full(wi) => (0..n)
                .map(|j| {
                    let mut acc = Interval::point(0.0);
                    for (k, &bk) in b.iter().enumerate() {
                        let c = wi[k * n + j];
                        if c != Interval::point(0.0) {
                            acc = acc + c * bk;
                        }
                    }
                    acc
                })
                .collect(),
        }
    }
}

/// W A W⁻¹ as expressions. A diagonal W is applied as (w_i · a_ij) / w_j so that interval
/// evaluation rounds the weights' ratio outwards.
pub(super) fn transformed(graph: &mut Graph, norm: &Norm, a: &[NodeId], n: usize) -> Vec<NodeId> {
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
    // The exact zeros need W invertible, which ρ < 1/2 proves.
    let reach = if radius.is_finite() {
        reachable(w, n)
    } else {
        vec![true; n * n]
    };
    (0..n * n)
        .map(|k| {
            if !reach[k] {
                // Exactly zero in the exact inverse (see `reachable`).
                return graph.constant(0.0);
            }
            let c = x[k];
            let exact = Interval::new((iv(c) - iv(radius)).lo, (iv(c) + iv(radius)).hi);
            graph.enclosed_constant(c, exact)
        })
        .collect()
}

/// Which entries (i, j) of W⁻¹ may be nonzero: by Cayley–Hamilton W⁻¹ is a polynomial in W
/// of degree n − 1, so (W⁻¹)_ij = 0 exactly unless j = i or j is reachable from i along
/// nonzero entries of W (i → k where W_ik ≠ 0). A triangular or block-diagonal W (the
/// Cholesky factor of a metric with a decoupled state) keeps its exact zeros, which the
/// exact test of condition 3 needs.
fn reachable(w: &[f64], n: usize) -> Vec<bool> {
    let mut r: Vec<bool> = (0..n * n).map(|k| k / n == k % n || w[k] != 0.0).collect();
    // Warshall's transitive closure.
    for m in 0..n {
        for i in 0..n {
            if r[i * n + m] {
                for j in 0..n {
                    if r[m * n + j] {
                        r[i * n + j] = true;
                    }
                }
            }
        }
    }
    r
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
pub(super) fn weighted_covector(graph: &mut Graph, norm: &Norm, b: &[NodeId]) -> Vec<NodeId> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::measure::mu_plain;
    use crate::core::model::scenario::Scenario;

    fn system(toml: &str) -> System {
        System::new(&Scenario::from_toml(toml).unwrap()).unwrap()
    }

    #[test]
    fn structural_zeros_of_the_inverse_weight_are_exact() {
        // A metric with x3 decoupled: its Cholesky factor is block diagonal, and so is the
        // exact inverse; the enclosure must keep those zeros exactly (and enclose the rest).
        let p = vec![
            vec![2.6, -1.4, 0.0],
            vec![-1.4, 3.0, 0.0],
            vec![0.0, 0.0, 1.3],
        ];
        let norm = Norm::metric(&p).unwrap();
        let (w, x) = norm.weight().unwrap();
        let mut g = Graph::new();
        let wi = inverse_constants(&mut g, &norm, 3);
        for k in 0..9 {
            let e = g.const_enclosure(wi[k]).unwrap();
            let (i, j) = (k / 3, k % 3);
            // W is the upper-triangular Cholesky factor: below its diagonal, and off the
            // blocks, the inverse is exactly 0.
            if (i != j && (i == 2 || j == 2)) || i > j {
                assert_eq!(e, Interval::point(0.0), "entry {k}");
            } else {
                assert!(
                    e.lo <= x[k] && x[k] <= e.hi && e.hi > e.lo,
                    "entry {k}: {e:?}"
                );
            }
        }
        // The reachability rule: an upper-triangular W has an upper-triangular inverse.
        let r = reachable(&[1.0, 2.0, 3.0, 0.0, 4.0, 5.0, 0.0, 0.0, 6.0], 3);
        assert_eq!(r, [true, true, true, false, true, true, false, false, true]);
        // And a full W a full one.
        assert!(reachable(w, 3)[0..2].iter().all(|&b| b));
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
