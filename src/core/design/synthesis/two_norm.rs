//! The 2-norm (and metric) case: condition 1 as second-order cones (n = 2) or LMIs (n ≥ 3)
//! for clarabel, condition 3 as the rank-one jump's exact equalities, the effort's rows.

use std::collections::HashSet;

use super::rows::{Design, Lin, PointRows};
use super::{Objective, SynthesisError, SynthesisOptions};
use crate::core::design::cone::{AffineRow, ConeProgram, combine, scale};
use crate::core::design::lmi::{self, LmiFailure, LmiOptions, SymAffine};
use crate::core::model::measure::NormKind;

/// The μ2 (or metric) case as a cone program for clarabel.
///
/// μ2(B) ≤ ℓ for B = W A(θ) W⁻¹ is S = (B + Bᵀ)/2 − ℓ I ⪯ 0, a matrix inequality whose
/// entries are affine in θ: for n = 2 a second-order cone ([`ConeProgram::nsd2`]; n = 1:
/// the scalar B − ℓ ≤ 0), for n ≥ 3 an LMI solved by cutting planes ([`lmi::minimise`]).
/// Condition 3 at a point of Σ (n ≥ 3) is μ2(a bᵀ) = (aᵀb + |a||b|)/2 ≤ 0 for the rank-one
/// jump, i.e. a along −b: linear equalities and one inequality ([`rank_one_jump`]).
/// Variables: θ, then the effort's auxiliaries.
pub(super) fn solve_socp(
    design: &Design<'_>,
    rows: &[PointRows],
    opts: &SynthesisOptions,
) -> Result<(Vec<f64>, f64), SynthesisError> {
    let p = design.p();
    let n = design.n;
    // The program's limits already include the check's slack: accept λmax ≤ 0 exactly.
    let lmi_opts = LmiOptions {
        tolerance: 0.0,
        // Aim 1e-3 of the rate inside: the cutting planes then stop after a few rounds,
        // and a law that tight would not certify anyway (see `raise_margin`).
        tighten: 1e-3 * (design.sys.c_bar().abs() + design.margin).max(1e-2),
        ..LmiOptions::default()
    };
    // First with condition 3 aimed a hair inside (the certificate proves it exactly); if
    // that has no answer, the exact program decides (so "infeasible" is about it alone).
    let mut outcome = None;
    for inset in [design.sigma_inset, 0.0] {
        let (mut cp, lmis, pinned) = condition_cones(design, rows, inset);
        let (nv, q_obj) = effort_rows(&mut cp, rows, opts, p);
        let r = lmi::minimise(&cp, &lmis, nv, &q_obj, &lmi_opts).map(|sol| {
            let eff = q_obj.iter().zip(&sol.x).map(|(a, b)| a * b).sum();
            (sol.x[..p].to_vec(), eff)
        });
        let done = r.is_ok();
        outcome = Some((r, pinned));
        if done {
            break;
        }
    }
    let (r, pinned_points) = outcome.expect("two attempts");
    r.map_err(|e| match e {
        LmiFailure::Infeasible => SynthesisError::Infeasible {
            basis: String::new(),
            limits: String::new(),
            reason: String::new(),
            hint: String::new(),
        },
        LmiFailure::NotConverged { worst } => SynthesisError::Solver(format!(
            "the cutting planes for the {n}×{n} matrix inequalities stopped with λmax {worst:.3e} above the limit (the law is borderline: try a margin)"
        )),
        LmiFailure::Solver(e) if pinned_points > 0 => SynthesisError::Solver(format!(
            "{e}; at {pinned_points} Σ point(s) ∇H is not along g, so condition 3 asks u⁺ = u⁻ there (μ2 of a rank-one a bᵀ is 0 only for a = −t b): type an H whose gradient is along g on Σ"
        )),
        LmiFailure::Solver(e) => SynthesisError::Solver(e),
    })
}

/// Conditions 1 and 3 at every point as rows, cones and (n ≥ 3) LMIs in θ; condition 3 on
/// the rank-one jump aimed `inset` (relative to its scale) inside. Also: how many Σ points
/// pin u⁺ − u⁻ to 0 (∇H not along g there).
fn condition_cones(
    design: &Design<'_>,
    rows: &[PointRows],
    inset: f64,
) -> (ConeProgram, Vec<SymAffine>, usize) {
    let n = design.n;
    let affine = Lin::affine;
    let minus = |l: &Lin, limit: f64| -> AffineRow {
        let (c, k) = affine(l);
        (c, k - limit)
    };
    let mut cp = ConeProgram::new();
    let mut lmis = Vec::new();
    let mut pinned_points = 0usize;
    for r in rows {
        for mc in &r.constraints {
            let e = |i: usize, j: usize| &mc.a[i * n + j];
            let limit = mc.limit + mc.slack;
            if mc.equality {
                cp.zero(affine(e(0, 0)));
            } else if n == 1 {
                // ℓ − B ≥ 0.
                cp.nonneg(&[scale(-1.0, &minus(e(0, 0), limit))]);
            } else if n == 2 {
                let s12 = combine(0.5, &affine(e(0, 1)), 0.5, &affine(e(1, 0)));
                cp.nsd2(&minus(e(0, 0), limit), &s12, &minus(e(1, 1), limit));
            } else if let Some((b, scale_m)) = (r.sigma && mc.limit == 0.0)
                .then(|| rank_one_row(&mc.a, n))
                .flatten()
            {
                let a = jump_vector(&mc.a, n, &b);
                pinned_points += usize::from(rank_one_jump(&mut cp, &a, &b, scale_m, inset));
            } else {
                lmis.push(SymAffine::from_fn(n, |i, j| {
                    let s = combine(0.5, &affine(e(i, j)), 0.5, &affine(e(j, i)));
                    if i == j { (s.0, s.1 - limit) } else { s }
                }));
            }
        }
    }
    (cp, lmis, pinned_points)
}

/// μ2(a' b̂ᵀ) ≤ 0 for a'(θ) = M(θ) b̂ (= |b| a(θ)): ‖a'‖ ≤ −a'·b̂, which holds iff the
/// part of a' across b̂ is 0 and a'·b̂ ≤ 0 — equalities and one inequality, exact (a cone
/// with no interior would be numerically fragile). The inequality is aimed `inset`·scale
/// inside where θ moves it. True when an equality pins a' (∇H not along g).
fn rank_one_jump(
    cp: &mut ConeProgram,
    a: &[AffineRow],
    b: &[f64],
    scale_m: f64,
    inset: f64,
) -> bool {
    let (along, across) = split_along(a, b, scale_m);
    let pinned = !across.is_empty();
    for r in across {
        cp.zero(r);
    }
    let inset = if along.0.is_empty() {
        0.0
    } else {
        inset * scale_m.max(1.0)
    };
    cp.nonneg(&[(scale(-1.0, &along).0, -along.1 - inset)]);
    pinned
}

/// a'·b̂ and the components of a' − (a'·b̂) b̂ that are not identically 0 (negligible
/// coefficients dropped).
fn split_along(a: &[AffineRow], b: &[f64], scale_m: f64) -> (AffineRow, Vec<AffineRow>) {
    let along = a.iter().zip(b).fold((Vec::new(), 0.0), |acc, (ai, bi)| {
        combine(1.0, &acc, *bi, ai)
    });
    let across = a
        .iter()
        .zip(b)
        .map(|(ai, bi)| negligible_dropped(combine(1.0, ai, -bi, &along), scale_m))
        .filter(|r| !r.0.is_empty() || r.1 != 0.0)
        .collect();
    (negligible_dropped(along, scale_m), across)
}

/// a'(θ) = M(θ) b̂ for a rank-one jump M = a bᵀ with b̂ = b/|b|.
fn jump_vector(m: &[Lin], n: usize, b: &[f64]) -> Vec<AffineRow> {
    let affine = Lin::affine;
    (0..n)
        .map(|i| {
            (0..n).fold((Vec::new(), 0.0), |acc, c| {
                combine(1.0, &acc, b[c], &affine(&m[i * n + c]))
            })
        })
        .collect()
}

/// How many Σ points of the program have ∇H not along g (condition 3 then pins
/// u⁺ − u⁻ to 0 there; only the rank-one μ2 path for n ≥ 3 says so).
pub(super) fn pinned_sigma_points(design: &Design<'_>, rows: &[PointRows]) -> usize {
    let n = design.n;
    if design.sys.norm.kind != NormKind::Two || n < 3 {
        return 0;
    }
    rows.iter()
        .filter(|r| r.sigma)
        .filter(|r| {
            r.constraints.iter().any(|mc| {
                mc.limit == 0.0
                    && rank_one_row(&mc.a, n).is_some_and(|(b, scale_m)| {
                        !split_along(&jump_vector(&mc.a, n, &b), &b, scale_m)
                            .1
                            .is_empty()
                    })
            })
        })
        .count()
}

/// The effort's auxiliaries and rows (the peak t for max-abs, s_k ≥ |θ_k| for sum-abs)
/// and the bounds |θ| ≤ B: the number of variables and the objective.
fn effort_rows(
    cp: &mut ConeProgram,
    rows: &[PointRows],
    opts: &SynthesisOptions,
    p: usize,
) -> (usize, Vec<f64>) {
    let affine = Lin::affine;
    let n_aux = match opts.objective {
        Objective::MaxAbs => 1,
        Objective::SumAbs => p,
    };
    let nv = p + n_aux;
    let bound = opts.coefficient_bound;
    for q in 0..p {
        cp.nonneg(&[(vec![(q, -1.0)], bound), (vec![(q, 1.0)], bound)]);
    }
    let mut q_obj = vec![0.0; nv];
    match opts.objective {
        Objective::MaxAbs => {
            let t = p;
            q_obj[t] = 1.0;
            let mut seen: HashSet<Vec<u64>> = HashSet::new();
            for r in rows.iter().filter(|r| !r.sigma) {
                for l in &r.inputs {
                    if !seen.insert(l.c.iter().map(|v| v.to_bits()).collect()) {
                        continue;
                    }
                    // t − u ≥ 0 and t + u ≥ 0.
                    let u = affine(l);
                    let tt: AffineRow = (vec![(t, 1.0)], 0.0);
                    cp.nonneg(&[combine(1.0, &tt, -1.0, &u), combine(1.0, &tt, 1.0, &u)]);
                }
            }
        }
        Objective::SumAbs => {
            for k in 0..p {
                q_obj[p + k] = 1.0;
                cp.nonneg(&[
                    (vec![(p + k, 1.0), (k, -1.0)], 0.0),
                    (vec![(p + k, 1.0), (k, 1.0)], 0.0),
                ]);
            }
        }
    }
    (nv, q_obj)
}

/// The row with coefficients (and constant) below 1e-12 of `scale` set to 0: what is left
/// of an exactly cancelling combination after rounding.
fn negligible_dropped(r: AffineRow, scale: f64) -> AffineRow {
    let eps = 1e-12 * scale;
    let mut merged: Vec<(usize, f64)> = Vec::new();
    let mut c = r.0;
    c.sort_by_key(|&(j, _)| j);
    for (j, v) in c {
        match merged.last_mut() {
            Some((k, w)) if *k == j => *w += v,
            _ => merged.push((j, v)),
        }
    }
    let c = merged.into_iter().filter(|(_, v)| v.abs() > eps).collect();
    (c, if r.1.abs() > eps { r.1 } else { 0.0 })
}

/// b̂ with every row of every coefficient matrix of M(θ) a multiple of b̂ (M = a(θ) bᵀ, a
/// rank-one jump with a fixed right factor), and the largest such row's norm (M's scale);
/// None when M is not of that form.
fn rank_one_row(m: &[Lin], n: usize) -> Option<(Vec<f64>, f64)> {
    let p = m[0].c.len();
    let coefficient = |q: usize, i: usize, c: usize| {
        let l = &m[i * n + c];
        if q == p { l.k } else { l.c[q] }
    };
    let row = |q: usize, i: usize| -> Vec<f64> { (0..n).map(|c| coefficient(q, i, c)).collect() };
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut best = (0.0, Vec::new());
    for q in 0..=p {
        for i in 0..n {
            let r = row(q, i);
            let nr = norm(&r);
            if nr > best.0 {
                best = (nr, r);
            }
        }
    }
    let (nb, b) = best;
    if nb == 0.0 || !nb.is_finite() {
        return None;
    }
    let b: Vec<f64> = b.iter().map(|v| v / nb).collect();
    for q in 0..=p {
        for i in 0..n {
            let r = row(q, i);
            let along: f64 = r.iter().zip(&b).map(|(x, y)| x * y).sum();
            let off = r
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - along * y).powi(2))
                .sum::<f64>()
                .sqrt();
            if off > 1e-12 * nb {
                return None;
            }
        }
    }
    Some((b, nb))
}
