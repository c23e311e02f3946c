//! The top eigenpair of an interval symmetric matrix, for the automatic H = λmax(S) + c̄ of
//! the 2-norm with n ≥ 3: a proof that λmax is simple for every matrix of the interval
//! matrix (a spectral gap), an entrywise enclosure of its unit eigenvector, and from those
//! the gradient of λmax along a family S(x) (the Hellmann–Feynman formula).
//!
//! Every bound holds for every symmetric S whose upper-triangle entries lie in the given
//! intervals; the floats of the midpoint's eigen-decomposition are only the points the
//! bounds are taken around.

use super::enclosure::sym_lambda_max;
use crate::core::expr::interval::Interval;

/// The simple top eigenvalue of every matrix of an interval symmetric matrix, and its unit
/// eigenvector (the sign with a nonnegative product with the midpoint's eigenvector).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SimpleTop {
    /// Encloses λmax(S) for every S.
    pub lambda: Interval,
    /// Entry i encloses z_i of the unit eigenvector z of λmax(S), for every S.
    pub vector: Vec<Interval>,
}

/// Index of entry (i, j) in an upper triangle stored row by row.
pub(crate) fn upper_index(n: usize, i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    i * n - i * (i + 1) / 2 + j
}

/// Proves λmax simple for every S with upper triangle in `upper` and encloses its unit
/// eigenvector; None when the gap is not proved (or an entry is unbounded).
///
/// With s the midpoint's top eigenvector (a float vector, not normalised), and for every S:
/// - ρ(S) = sᵀSs/sᵀs ≤ λ1(S), so the interval evaluation's lower end L bounds λ1 below;
/// - λ2(S) ≤ max over x ⊥ s of the Rayleigh quotient (Courant–Fischer), which equals the
///   one of S − σ ssᵀ/sᵀs for any σ ≥ 0 and so is ≤ λmax(S − σ ssᵀ/sᵀs) ≤ t2 by
///   [`sym_lambda_max`] on that interval matrix;
/// - L > t2 proves λ1(S) > λ2(S): λmax is simple. With the unit x = s/|s| and the residual
///   r = Sx − ρx, writing x = cos θ z + sin θ w (w ⊥ z unit), |r|² ≥ sin²θ min_{j≥2}(λ_j − ρ)²
///   ≥ sin²θ (L − t2)², so sin θ ≤ ε = |r|/(L − t2), and z_i ∈ [√(1 − ε²), 1]·x_i + [−ε, ε].
pub(crate) fn simple_top_eigen(upper: &[Interval], n: usize) -> Option<SimpleTop> {
    if n == 0 || upper.iter().any(|v| !v.is_bounded()) {
        return None;
    }
    let entry = |i: usize, j: usize| upper[upper_index(n, i, j)];
    let mc = nalgebra::DMatrix::from_fn(n, n, |i, j| entry(i, j).mid());
    let eig = nalgebra::SymmetricEigen::new(mc);
    let order = {
        let mut o: Vec<usize> = (0..n).collect();
        o.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        o
    };
    let s: Vec<f64> = eig.eigenvectors.column(order[0]).iter().copied().collect();
    let p = Interval::point;
    let mut den = p(0.0);
    for &si in &s {
        den = den + p(si) * p(si);
    }
    // ρ over the interval matrix, and S s (its rows) for the residual.
    let mut ss = vec![p(0.0); n];
    let mut num = p(0.0);
    for i in 0..n {
        for j in 0..n {
            ss[i] = ss[i] + entry(i, j) * p(s[j]);
        }
        num = num + p(s[i]) * ss[i];
    }
    let rho = num / den;
    // σ pushes the direction of s below the rest of the spectrum.
    let spread = eig.eigenvalues[order[0]] - eig.eigenvalues[order[n - 1]];
    let sigma = p(2.0 * spread.max(0.0) + f64::MIN_POSITIVE);
    let mut deflated = Vec::with_capacity(upper.len());
    for i in 0..n {
        for j in i..n {
            deflated.push(entry(i, j) - sigma * p(s[i]) * p(s[j]) / den);
        }
    }
    let t2 = sym_lambda_max(&deflated, n).hi;
    // NaN (from an unbounded bound) is no gap either.
    let gap = (p(rho.lo) - p(t2)).lo;
    if gap.is_nan() || gap <= 0.0 {
        return None;
    }
    let mut r2 = p(0.0);
    for i in 0..n {
        r2 = r2 + (ss[i] - rho * p(s[i])).powi(2);
    }
    let norm_s = den.sqrt();
    let eps = (r2.sqrt() / (norm_s * p(gap))).hi.min(1.0);
    let cos = Interval::new((p(1.0) - p(eps).powi(2)).sqrt().lo.max(0.0), 1.0);
    let wiggle = Interval::new(-eps, eps);
    let vector = s
        .iter()
        .map(|&si| {
            let z = cos * (p(si) / norm_s) + wiggle;
            z.intersect(Interval::new(-1.0, 1.0)).unwrap_or(z)
        })
        .collect();
    let lambda = sym_lambda_max(upper, n);
    let lambda = Interval::new(lambda.lo.max(rho.lo), lambda.hi);
    Some(SimpleTop { lambda, vector })
}

/// ∂λmax/∂x_k = zᵀ (∂S/∂x_k) z for a family S(x) whose top eigenvalue is simple (it is then
/// as smooth as S), with z the unit eigenvector. `vector` encloses z; `d_upper(p, k)`
/// encloses ∂S_p/∂x_k for entry p of the upper triangle (row by row).
pub(crate) fn top_eigenvalue_gradient(
    vector: &[Interval],
    n_states: usize,
    d_upper: impl Fn(usize, usize) -> Interval,
) -> Vec<Interval> {
    let m = vector.len();
    (0..n_states)
        .map(|k| {
            let mut acc = Interval::point(0.0);
            for i in 0..m {
                acc = acc + vector[i].powi(2) * d_upper(upper_index(m, i, i), k);
                for j in i + 1..m {
                    let off = vector[i] * vector[j] * d_upper(upper_index(m, i, j), k);
                    acc = acc + Interval::point(2.0) * off;
                }
            }
            acc
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upper_of(m: &nalgebra::DMatrix<f64>, radius: f64) -> Vec<Interval> {
        let n = m.nrows();
        let mut u = Vec::new();
        for i in 0..n {
            for j in i..n {
                u.push(Interval::new(m[(i, j)] - radius, m[(i, j)] + radius));
            }
        }
        u
    }

    #[test]
    fn the_gap_and_the_eigenvector_enclose_sampled_matrices() {
        let base = nalgebra::DMatrix::from_row_slice(
            3,
            3,
            &[-2.0, 0.4, 0.1, 0.4, -1.0, 0.3, 0.1, 0.3, 0.5],
        );
        let radius = 0.05;
        let top = simple_top_eigen(&upper_of(&base, radius), 3).expect("a gap");
        // Every symmetric matrix within the radius: its λmax and unit eigenvector inside.
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..500 {
            let mut m = base.clone();
            for i in 0..3 {
                for j in i..3 {
                    let d = radius * next();
                    m[(i, j)] += d;
                    if i != j {
                        m[(j, i)] += d;
                    }
                }
            }
            let e = nalgebra::SymmetricEigen::new(m);
            let k = (0..3)
                .max_by(|&a, &b| e.eigenvalues[a].total_cmp(&e.eigenvalues[b]))
                .unwrap();
            assert!(top.lambda.contains(e.eigenvalues[k]), "{top:?}");
            let mut z: Vec<f64> = e.eigenvectors.column(k).iter().copied().collect();
            let mid: Vec<f64> = top.vector.iter().map(|v| v.mid()).collect();
            if z.iter().zip(&mid).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                z.iter_mut().for_each(|v| *v = -*v);
            }
            for (zi, vi) in z.iter().zip(&top.vector) {
                assert!(vi.contains(*zi), "{zi} not in {vi:?}");
            }
        }
    }

    #[test]
    fn a_double_top_eigenvalue_has_no_gap() {
        let m = nalgebra::DMatrix::from_row_slice(
            3,
            3,
            &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0],
        );
        assert!(simple_top_eigen(&upper_of(&m, 0.0), 3).is_none());
        assert!(simple_top_eigen(&upper_of(&m, 1e-3), 3).is_none());
        // A clear gap on a point matrix gives an eigenvector a few ulps wide.
        let m = nalgebra::DMatrix::from_row_slice(
            3,
            3,
            &[2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0],
        );
        let top = simple_top_eigen(&upper_of(&m, 0.0), 3).unwrap();
        assert!(top.vector[0].contains(1.0) || top.vector[0].contains(-1.0));
        assert!(top.vector.iter().all(|v| v.width() < 1e-12), "{top:?}");
    }
}
