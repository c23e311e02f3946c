//! Condition 3's measure μ(d·a bᵀ) of the rank-one jump g(u⁺ − u⁻)∇Hᵀ over intervals: an
//! exact proof that it is ≤ 0 from the sign structure, and an enclosure of its value.

use super::enclosure::max_of;
use crate::core::expr::interval::Interval;
use crate::core::model::measure::NormKind;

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
pub(super) fn rank_one_nonpositive(
    kind: NormKind,
    a: &[Interval],
    d: Interval,
    b: &[Interval],
) -> bool {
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
pub(super) fn rank_one_measure(
    kind: NormKind,
    a: &[Interval],
    d: Interval,
    b: &[Interval],
) -> Interval {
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
