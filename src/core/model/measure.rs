//! Matrix measures (logarithmic norms) μ1, μ2, μ∞ and their weighted versions.
//!
//! For a vector norm |x| = |W x|_p with invertible W, the induced measure is
//! μ(A) = μ_p(W A W⁻¹). The metric norm |x| = sqrt(xᵀ P x) with P ≻ 0 is the case p = 2 with
//! W = Lᵀ where P = L Lᵀ (Cholesky), so μ_P(A) = λmax(L⁻¹ (PA + AᵀP)/2 L⁻ᵀ), the largest
//! generalised eigenvalue of (PA + AᵀP)/2 with respect to P.
//!
//! Matrices are row-major slices of length n². Closed forms serve n = 2 and 3; nalgebra's
//! symmetric eigen-solver serves larger n for μ2.

use nalgebra::{DMatrix, SymmetricEigen};

use crate::core::expr::nan_max;

/// Which p-norm underlies the measure. Written "1", "2" or "inf" (also "∞", "infinity")
/// in scenarios, JSON and sessions: written as that string too, not as a unit variant (RON,
/// the format of eframe's sessions, writes a variant named "1" as `r#1`, which the string
/// it is read back from can never be, so that no saved session came back).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum NormKind {
    /// |x|₁, measure = max column sum with the diagonal taken signed.
    #[serde(rename = "1")]
    #[default]
    One,
    /// |x|₂, measure = λmax of the symmetric part.
    #[serde(rename = "2")]
    Two,
    /// |x|∞, measure = max row sum with the diagonal taken signed.
    #[serde(rename = "inf")]
    Inf,
}

/// A norm name that is not "1", "2" or "inf".
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("norm = \"{0}\": use \"1\", \"2\" or \"inf\"")]
pub struct UnknownNorm(pub String);

impl std::str::FromStr for NormKind {
    type Err = UnknownNorm;

    fn from_str(s: &str) -> Result<Self, UnknownNorm> {
        match s.trim() {
            "1" => Ok(Self::One),
            "2" => Ok(Self::Two),
            "inf" | "∞" | "infinity" => Ok(Self::Inf),
            other => Err(UnknownNorm(other.to_string())),
        }
    }
}

impl TryFrom<String> for NormKind {
    type Error = UnknownNorm;

    fn try_from(s: String) -> Result<Self, UnknownNorm> {
        s.parse()
    }
}

impl From<NormKind> for String {
    fn from(n: NormKind) -> String {
        n.as_str().to_string()
    }
}

impl std::fmt::Display for NormKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl NormKind {
    /// "1", "2" or "inf".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::One => "1",
            Self::Two => "2",
            Self::Inf => "inf",
        }
    }
}

/// Errors building a weighted norm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    /// Wrong number of weights or a metric of the wrong shape.
    #[error("{what} must be {expected}, got {got}")]
    Shape {
        /// Which input.
        what: &'static str,
        /// What was expected.
        expected: String,
        /// What was given.
        got: String,
    },
    /// A weight that is zero, negative or not finite.
    #[error(
        "weight {index} is {value}; weights must be positive and finite (W must be invertible)"
    )]
    SingularWeights {
        /// Zero-based index.
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// P not symmetric positive definite.
    #[error("metric P is not symmetric positive definite: {0}")]
    NotPositiveDefinite(String),
    /// A metric given with a 1 or ∞ norm, or weights with a metric.
    #[error("{0}")]
    Conflict(String),
}

/// A norm on ℝⁿ with its induced matrix measure.
#[derive(Debug, Clone, PartialEq)]
pub struct Norm {
    /// The underlying p.
    pub kind: NormKind,
    n: usize,
    /// W (row-major), or None for the unweighted norm.
    w: Option<Vec<f64>>,
    /// W⁻¹ (row-major).
    w_inv: Option<Vec<f64>>,
    /// Diagonal of W when W is diagonal (fast path).
    diag: Option<Vec<f64>>,
}

/// What the maximum in a measure was attained by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Branch {
    /// Column (μ1) or row (μ∞) attaining the max; 0 for μ2.
    pub index: usize,
    /// Whether another branch is within tolerance of the max (the measure is not
    /// differentiable there, so ∇H is one-sided).
    pub ambiguous: bool,
}

impl Norm {
    /// The unweighted p-norm on ℝⁿ.
    pub fn plain(kind: NormKind, n: usize) -> Self {
        Self {
            kind,
            n,
            w: None,
            w_inv: None,
            diag: None,
        }
    }

    /// A norm with diagonal weights W = diag(w): |x| = |W x|_p.
    pub fn diagonal(kind: NormKind, weights: &[f64]) -> Result<Self, MeasureError> {
        for (i, &w) in weights.iter().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(MeasureError::SingularWeights { index: i, value: w });
            }
        }
        let n = weights.len();
        let mut w = vec![0.0; n * n];
        let mut wi = vec![0.0; n * n];
        for i in 0..n {
            w[i * n + i] = weights[i];
            wi[i * n + i] = 1.0 / weights[i];
        }
        Ok(Self {
            kind,
            n,
            w: Some(w),
            w_inv: Some(wi),
            diag: Some(weights.to_vec()),
        })
    }

    /// The metric norm |x| = sqrt(xᵀ P x), P symmetric positive definite (given row-major).
    pub fn metric(p: &[Vec<f64>]) -> Result<Self, MeasureError> {
        let n = p.len();
        if p.iter().any(|r| r.len() != n) {
            return Err(MeasureError::Shape {
                what: "metric P",
                expected: format!("a square {n}×{n} matrix"),
                got: format!(
                    "rows of lengths {:?}",
                    p.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            });
        }
        let m = DMatrix::from_fn(n, n, |i, j| p[i][j]);
        if m.iter().any(|v| !v.is_finite()) {
            return Err(MeasureError::NotPositiveDefinite(
                "it has non-finite entries".into(),
            ));
        }
        let asym = (&m - m.transpose()).abs().max();
        if asym > 1e-12 * m.abs().max().max(1.0) {
            return Err(MeasureError::NotPositiveDefinite(format!(
                "it is not symmetric (max |P - Pᵀ| = {asym:.3e})"
            )));
        }
        let eig = SymmetricEigen::new(m.clone()).eigenvalues;
        let min_eig = eig.min();
        if min_eig <= 1e-12 * eig.max().abs().max(1e-300) {
            return Err(MeasureError::NotPositiveDefinite(format!(
                "its smallest eigenvalue is {min_eig:.3e}"
            )));
        }
        let chol = m.cholesky().ok_or_else(|| {
            MeasureError::NotPositiveDefinite("Cholesky factorisation failed".into())
        })?;
        let l = chol.l();
        let w = l.transpose();
        let w_inv = w
            .clone()
            .try_inverse()
            .ok_or_else(|| MeasureError::NotPositiveDefinite("Lᵀ is singular".into()))?;
        Ok(Self {
            kind: NormKind::Two,
            n,
            w: Some(row_major(&w)),
            w_inv: Some(row_major(&w_inv)),
            diag: None,
        })
    }

    /// A general weight W (row-major n×n), which must be invertible.
    pub fn weighted(kind: NormKind, w: &[Vec<f64>]) -> Result<Self, MeasureError> {
        let n = w.len();
        if w.iter().any(|r| r.len() != n) {
            return Err(MeasureError::Shape {
                what: "W",
                expected: format!("a square {n}×{n} matrix"),
                got: "ragged rows".into(),
            });
        }
        let m = DMatrix::from_fn(n, n, |i, j| w[i][j]);
        let inv = m
            .clone()
            .try_inverse()
            .filter(|inv| inv.iter().all(|v| v.is_finite()));
        let Some(inv) = inv else {
            return Err(MeasureError::Conflict(
                "W is singular (not invertible)".into(),
            ));
        };
        let cond = m.norm() * inv.norm();
        if !cond.is_finite() || cond > 1e12 {
            return Err(MeasureError::Conflict(format!(
                "W is numerically singular (condition number ≈ {cond:.2e})"
            )));
        }
        Ok(Self {
            kind,
            n,
            w: Some(row_major(&m)),
            w_inv: Some(row_major(&inv)),
            diag: None,
        })
    }

    /// W and W⁻¹ (row-major), or None for the unweighted norm.
    pub fn weight(&self) -> Option<(&[f64], &[f64])> {
        match (&self.w, &self.w_inv) {
            (Some(w), Some(wi)) => Some((w, wi)),
            _ => None,
        }
    }

    /// The diagonal of W when W is diagonal.
    pub(crate) fn diagonal_weights(&self) -> Option<&[f64]> {
        self.diag.as_deref()
    }

    /// Whether the norm carries a weight.
    pub fn is_weighted(&self) -> bool {
        self.w.is_some()
    }

    /// Writes W A W⁻¹ into `out` (or copies A when unweighted).
    #[inline]
    pub fn transform(&self, a: &[f64], n: usize, out: &mut [f64]) {
        match (&self.diag, &self.w, &self.w_inv) {
            (Some(d), _, _) => {
                for i in 0..n {
                    for j in 0..n {
                        out[i * n + j] = d[i] * a[i * n + j] / d[j];
                    }
                }
            }
            (None, Some(w), Some(wi)) => {
                let mut tmp = [0.0f64; 64];
                let mut tmp_vec;
                let t: &mut [f64] = if n * n <= 64 {
                    &mut tmp[..n * n]
                } else {
                    tmp_vec = vec![0.0; n * n];
                    &mut tmp_vec
                };
                matmul(w, a, n, t);
                matmul(t, wi, n, out);
            }
            _ => out[..n * n].copy_from_slice(&a[..n * n]),
        }
    }

    /// μ(A) for the n×n row-major matrix `a`.
    #[inline]
    pub fn mu(&self, a: &[f64], n: usize) -> f64 {
        if self.w.is_none() {
            return mu_plain(self.kind, a, n);
        }
        let mut buf = [0.0f64; 64];
        if n * n <= 64 {
            self.transform(a, n, &mut buf);
            mu_plain(self.kind, &buf[..n * n], n)
        } else {
            let mut m = vec![0.0; n * n];
            self.transform(a, n, &mut m);
            mu_plain(self.kind, &m, n)
        }
    }

    /// μ(A) with the branch that attains it.
    pub(crate) fn mu_branch(&self, a: &[f64], n: usize) -> (f64, Branch) {
        let mut m = vec![0.0; n * n];
        self.transform(a, n, &mut m);
        mu_branch_plain(self.kind, &m, n)
    }

    /// The gradient of μ(A(x)) given the partial derivatives ∂A/∂x_k (row-major n×n blocks,
    /// one per k, in `da`), along the active branch: for μ1/μ∞ the column/row attaining the max
    /// (its off-diagonal absolute values differentiated through their signs), for μ2 the top
    /// eigenvector v of the transformed symmetric part (∂λ = vᵀ ∂M v). A is transformed, the
    /// branch found and the eigenvector computed once for all k. Returns the branch, whose
    /// `ambiguous` flag says the gradient is one-sided.
    pub fn mu_gradient(&self, a: &[f64], da: &[f64], n: usize, grad: &mut [f64]) -> Branch {
        let mut m = vec![0.0; n * n];
        self.transform(a, n, &mut m);
        let (top, mut branch) = mu_branch_plain(self.kind, &m, n);
        let v = if self.kind == NormKind::Two {
            top_eigenvector_sym(&m, n)
        } else {
            Vec::new()
        };
        let mut dm = vec![0.0; n * n];
        for (gk, dak) in grad.iter_mut().zip(da.chunks_exact(n * n)) {
            self.transform(dak, n, &mut dm);
            *gk = match self.kind {
                NormKind::One | NormKind::Inf => {
                    let b = branch.index;
                    let mut s = dm[b * n + b];
                    for l in 0..n {
                        if l != b {
                            // μ1 sums column b, μ∞ row b.
                            let e = if self.kind == NormKind::One {
                                l * n + b
                            } else {
                                b * n + l
                            };
                            // |m_e| has a kink where m_e = 0 and moves: the gradient is
                            // one-sided there.
                            if m[e].abs() <= 1e-9 * top.abs().max(1.0) && dm[e] != 0.0 {
                                branch.ambiguous = true;
                            }
                            s += crate::core::expr::sign(m[e]) * dm[e];
                        }
                    }
                    s
                }
                NormKind::Two => {
                    let mut s = 0.0;
                    for i in 0..n {
                        for j in 0..n {
                            s += v[i] * dm[i * n + j] * v[j];
                        }
                    }
                    s
                }
            };
        }
        branch
    }

    /// |x| in this norm.
    pub fn norm_vec(&self, x: &[f64]) -> f64 {
        let n = x.len();
        let y: Vec<f64> = match &self.w {
            None => x.to_vec(),
            Some(w) => (0..n)
                .map(|i| (0..n).map(|j| w[i * n + j] * x[j]).sum())
                .collect(),
        };
        match self.kind {
            NormKind::One => y.iter().map(|v| v.abs()).sum(),
            NormKind::Two => y.iter().map(|v| v * v).sum::<f64>().sqrt(),
            NormKind::Inf => y.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
        }
    }

    /// The induced matrix norm ‖A‖ (of W A W⁻¹).
    pub fn induced_norm(&self, a: &[f64], n: usize) -> f64 {
        let mut m = vec![0.0; n * n];
        self.transform(a, n, &mut m);
        match self.kind {
            NormKind::One => (0..n)
                .map(|j| (0..n).map(|i| m[i * n + j].abs()).sum::<f64>())
                .fold(0.0, f64::max),
            NormKind::Inf => (0..n)
                .map(|i| (0..n).map(|j| m[i * n + j].abs()).sum::<f64>())
                .fold(0.0, f64::max),
            NormKind::Two => {
                let mm = DMatrix::from_row_slice(n, n, &m);
                mm.singular_values().max()
            }
        }
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            v[i * n + j] = m[(i, j)];
        }
    }
    v
}

fn matmul(a: &[f64], b: &[f64], n: usize, out: &mut [f64]) {
    for i in 0..n {
        for j in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += a[i * n + k] * b[k * n + j];
            }
            out[i * n + j] = s;
        }
    }
}

/// Unweighted μ_p(A), closed forms for n ≤ 3.
#[inline]
pub(crate) fn mu_plain(kind: NormKind, a: &[f64], n: usize) -> f64 {
    match kind {
        NormKind::One => mu1(a, n),
        NormKind::Inf => mu_inf(a, n),
        NormKind::Two => mu2(a, n),
    }
}

/// μ1(A) = max_j [a_jj + Σ_{i≠j} |a_ij|].
#[inline]
pub fn mu1(a: &[f64], n: usize) -> f64 {
    if n == 2 {
        return nan_max(a[0] + a[2].abs(), a[3] + a[1].abs());
    }
    let mut best = f64::NEG_INFINITY;
    for j in 0..n {
        let mut s = a[j * n + j];
        for i in 0..n {
            if i != j {
                s += a[i * n + j].abs();
            }
        }
        best = nan_max(best, s);
    }
    best
}

/// μ∞(A) = max_i [a_ii + Σ_{j≠i} |a_ij|].
#[inline]
pub(crate) fn mu_inf(a: &[f64], n: usize) -> f64 {
    if n == 2 {
        return nan_max(a[0] + a[1].abs(), a[3] + a[2].abs());
    }
    let mut best = f64::NEG_INFINITY;
    for i in 0..n {
        let mut s = a[i * n + i];
        for j in 0..n {
            if i != j {
                s += a[i * n + j].abs();
            }
        }
        best = nan_max(best, s);
    }
    best
}

/// μ2(A) = λmax((A + Aᵀ)/2).
#[inline]
pub fn mu2(a: &[f64], n: usize) -> f64 {
    match n {
        1 => a[0],
        2 => {
            let m = 0.5 * (a[0] + a[3]);
            let d = 0.5 * (a[0] - a[3]);
            let o = 0.5 * (a[1] + a[2]);
            m + d.hypot(o)
        }
        3 => sym3_max_eig(a).unwrap_or_else(|| mu2_eigen(a, 3)),
        _ => mu2_eigen(a, n),
    }
}

/// λmax of the symmetric part by the symmetric eigen-solver (accurate to ε‖A‖ whatever
/// the multiplicity).
fn mu2_eigen(a: &[f64], n: usize) -> f64 {
    let s = DMatrix::from_fn(n, n, |i, j| 0.5 * (a[i * n + j] + a[j * n + i]));
    if s.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    SymmetricEigen::new(s).eigenvalues.max()
}

/// Largest eigenvalue of the symmetric part of a 3×3 matrix (trigonometric method); None
/// when the top eigenvalue is (nearly) double, where acos loses √ε and the eigen-solver is
/// used instead.
fn sym3_max_eig(a: &[f64]) -> Option<f64> {
    let s = |i: usize, j: usize| 0.5 * (a[i * 3 + j] + a[j * 3 + i]);
    let (a11, a22, a33) = (s(0, 0), s(1, 1), s(2, 2));
    let (a12, a13, a23) = (s(0, 1), s(0, 2), s(1, 2));
    let p1 = a12 * a12 + a13 * a13 + a23 * a23;
    let q = (a11 + a22 + a33) / 3.0;
    if !(p1.is_finite() && q.is_finite()) {
        return Some(f64::NAN);
    }
    let p2 = (a11 - q).powi(2) + (a22 - q).powi(2) + (a33 - q).powi(2) + 2.0 * p1;
    if p2 <= 1e-300 {
        return Some(q);
    }
    let p = (p2 / 6.0).sqrt();
    let (b11, b22, b33) = ((a11 - q) / p, (a22 - q) / p, (a33 - q) / p);
    let (b12, b13, b23) = (a12 / p, a13 / p, a23 / p);
    let det = b11 * (b22 * b33 - b23 * b23) - b12 * (b12 * b33 - b23 * b13)
        + b13 * (b12 * b23 - b22 * b13);
    let r = (det / 2.0).clamp(-1.0, 1.0);
    // r → −1 is a double top eigenvalue (φ → π/3): there acos(r) has error ε/√(1 + r).
    if r < -1.0 + 1e-4 {
        return None;
    }
    let phi = r.acos() / 3.0;
    Some(q + 2.0 * p * phi.cos())
}

fn mu_branch_plain(kind: NormKind, m: &[f64], n: usize) -> (f64, Branch) {
    match kind {
        NormKind::One | NormKind::Inf => {
            let vals: Vec<f64> = (0..n)
                .map(|k| {
                    let mut s = m[k * n + k];
                    for l in 0..n {
                        if l != k {
                            s += if kind == NormKind::One {
                                m[l * n + k].abs()
                            } else {
                                m[k * n + l].abs()
                            };
                        }
                    }
                    s
                })
                .collect();
            let mut best = 0;
            for k in 1..n {
                if vals[k] > vals[best] {
                    best = k;
                }
            }
            let top = vals[best];
            let tol = 1e-9 * top.abs().max(1.0);
            let ambiguous = vals
                .iter()
                .enumerate()
                .any(|(k, &v)| k != best && (top - v).abs() <= tol);
            (
                top,
                Branch {
                    index: best,
                    ambiguous,
                },
            )
        }
        NormKind::Two => {
            let s = DMatrix::from_fn(n, n, |i, j| 0.5 * (m[i * n + j] + m[j * n + i]));
            if s.iter().any(|v| !v.is_finite()) {
                return (
                    f64::NAN,
                    Branch {
                        index: 0,
                        ambiguous: true,
                    },
                );
            }
            let mut e: Vec<f64> = SymmetricEigen::new(s).eigenvalues.iter().copied().collect();
            e.sort_by(|a, b| b.total_cmp(a));
            let top = e[0];
            let ambiguous = n > 1 && (e[0] - e[1]).abs() <= 1e-9 * top.abs().max(1.0);
            (
                top,
                Branch {
                    index: 0,
                    ambiguous,
                },
            )
        }
    }
}

fn top_eigenvector_sym(m: &[f64], n: usize) -> Vec<f64> {
    let s = DMatrix::from_fn(n, n, |i, j| 0.5 * (m[i * n + j] + m[j * n + i]));
    let eig = SymmetricEigen::new(s);
    let mut best = 0;
    for k in 1..n {
        if eig.eigenvalues[k] > eig.eigenvalues[best] {
            best = k;
        }
    }
    eig.eigenvectors.column(best).iter().copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_example1_mu1_open_loop() {
        // J = diag(-4, 2 x2 - 6); μ1 = max(-4, 2 x2 - 6).
        for x2 in [-3.0, 0.0, 1.0, 2.0, 5.5] {
            let j = [-4.0, 0.0, 0.0, 2.0 * x2 - 6.0];
            assert_relative_eq!(mu1(&j, 2), f64::max(-4.0, 2.0 * x2 - 6.0));
        }
    }

    #[test]
    fn mu2_3x3_closed_form_matches_eigen_solver() {
        let a = [1.0, 2.0, -0.5, 0.3, -2.0, 1.1, 4.0, 0.2, 0.7];
        let s = DMatrix::from_fn(3, 3, |i, j| 0.5 * (a[i * 3 + j] + a[j * 3 + i]));
        let reference = SymmetricEigen::new(s).eigenvalues.max();
        assert_relative_eq!(mu2(&a, 3), reference, epsilon = 1e-12);
    }

    #[test]
    fn metric_norm_is_generalised_eigenvalue() {
        let p = vec![vec![2.0, 0.5], vec![0.5, 1.0]];
        let norm = Norm::metric(&p).unwrap();
        let a = [-1.0, 3.0, 0.0, -2.0];
        // λmax of P^{-1} (PA + AᵀP)/2 computed independently.
        let pm = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let am = DMatrix::from_row_slice(2, 2, &a);
        let s = (&pm * &am + am.transpose() * &pm) * 0.5;
        let g = pm.clone().try_inverse().unwrap() * s;
        let ev = g.complex_eigenvalues();
        let reference = ev.iter().map(|c| c.re).fold(f64::NEG_INFINITY, f64::max);
        assert_relative_eq!(norm.mu(&a, 2), reference, epsilon = 1e-12);
    }

    #[test]
    fn gradient_along_the_active_branch_matches_central_differences() {
        // A(x) = A0 + x1 A1 + x2 A2 at a point where every measure has a unique branch.
        let a0 = [-1.0, 2.0, 0.5, -3.0];
        let da = [0.3, -1.0, 0.7, 0.2, -0.4, 0.6, 1.1, -0.9];
        let at = |x: [f64; 2]| -> Vec<f64> {
            (0..4)
                .map(|e| a0[e] + x[0] * da[e] + x[1] * da[4 + e])
                .collect()
        };
        let x = [0.37, -0.21];
        let norms = [
            Norm::plain(NormKind::One, 2),
            Norm::plain(NormKind::Inf, 2),
            Norm::plain(NormKind::Two, 2),
            Norm::diagonal(NormKind::One, &[1.0, 3.0]).unwrap(),
            Norm::metric(&[vec![2.0, 0.5], vec![0.5, 1.0]]).unwrap(),
        ];
        for norm in norms {
            let mut g = [0.0; 2];
            let br = norm.mu_gradient(&at(x), &da, 2, &mut g);
            assert!(!br.ambiguous);
            for k in 0..2 {
                let h = 1e-6;
                let (mut up, mut dn) = (x, x);
                up[k] += h;
                dn[k] -= h;
                let fd = (norm.mu(&at(up), 2) - norm.mu(&at(dn), 2)) / (2.0 * h);
                assert_relative_eq!(g[k], fd, epsilon = 1e-6);
            }
        }
    }

    #[test]
    fn rejects_singular_weights_and_indefinite_metric() {
        assert!(Norm::diagonal(NormKind::One, &[1.0, 0.0]).is_err());
        assert!(Norm::metric(&[vec![1.0, 2.0], vec![2.0, 1.0]]).is_err());
        assert!(Norm::metric(&[vec![1.0, 0.0], vec![0.5, 1.0]]).is_err());
    }
}
