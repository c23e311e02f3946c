//! A metric P ≻ 0 for the 2-norm |x|_P = sqrt(xᵀ P x), for any n: second-order cones for
//! n = 2, cutting-plane LMIs ([`super::lmi`]) for n ≥ 3.
//!
//! With u± fixed, the conditions in the metric P are linear matrix inequalities in P:
//! P A⁺ + A⁺ᵀ P + 2c P ⪯ 0 at the sampled points of S̄⁺ (A⁺ = ∂F⁺/∂x), the same with A⁻
//! on S̄⁻, and P M + Mᵀ P ⪯ 0 on Σ (M = g (u⁺ − u⁻) ∇Hᵀ: μ_P(M) ≤ 0), with I ⪯ P ⪯ κ I
//! bounding the condition number. For n = 2 each LMI is a second-order cone (exact). For
//! n ≥ 3 the LMIs are solved by eigenvector cuts, and Σ's are exact without any cone: M is
//! rank one, a bᵀ with a = F⁺ − F⁻ and b = ∇H, and (Pa) bᵀ + b (Pa)ᵀ ⪯ 0 iff Pa = −t b with
//! t ≥ 0, i.e. linear equalities (no part of Pa across b) and one inequality. The largest c
//! is found by bisection on feasibility (a program the solver cannot settle counts as
//! infeasible: the rate claimed is always one a P was found for); among feasible P the one
//! with the smallest κ is returned.
//!
//! The regions S± and ∇H come from the scenario's H. When H is the automatic μ(∂f/∂x) + c̄,
//! it depends on the norm itself, so the regions are re-sampled with the new P and the
//! program solved again (a few rounds); the final check with the metric found says whether
//! the conditions hold for the H it induces.

use crate::core::analysis::{ConditionsReport, check_conditions, sample_regions};
use crate::core::design::cone::{AffineRow, ConeProgram};
use crate::core::design::lmi::{self, LmiOptions, SymAffine};
use crate::core::model::measure::NormKind;
use crate::core::model::measure::{Norm, mu_plain};
use crate::core::model::scenario::Scenario;
use crate::core::model::system::{Field, Loop, System};

/// What the metric search found.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MetricSearch {
    /// P, n×n, rows.
    pub p: Vec<Vec<f64>>,
    /// The rate of the P written on the samples (of the last round's regions): the
    /// bisection's rate, or less where P's rounding costs some.
    pub rate: f64,
    /// κ with I ⪯ P ⪯ κ I.
    pub condition: f64,
    /// Sampled points (S̄⁺, S̄⁻, Σ).
    pub points: [usize; 3],
    /// Rounds (regions re-sampled with the new metric).
    pub rounds: usize,
    /// The three conditions with the metric found (and the H it induces).
    pub check: ConditionsReport,
}

/// Errors of the metric search.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricError {
    /// n = 1 has no metric to choose.
    #[error("the metric search needs n ≥ 2 (n = {0}: every metric is a multiple of |x|)")]
    Dimension(usize),
    /// No P works even for c = c_min.
    #[error("no metric P makes the conditions hold on the samples, even at rate {0}")]
    Infeasible(f64),
    /// Conditions 1 and 2 alone are feasible, condition 3 is not.
    #[error(
        "no metric P satisfies condition 3 on Σ: μ_P(g(u⁺−u⁻)∇Hᵀ) = 0 for a rank-one jump needs P·g(u⁺−u⁻) parallel to −∇H at every point of Σ (conditions 1 and 2 alone are feasible)"
    )]
    Sigma,
    /// The P found is not numerically positive definite (κ at its bound).
    #[error("the metric found is not positive definite in floating point (κ too large)")]
    NotDefinite,
    /// The scenario does not compile.
    #[error("{0}")]
    Scenario(String),
}

/// The sampled Jacobians (n², row-major) on S̄⁺ and S̄⁻ (Σ points count for both) and the
/// jumps on Σ as (a, b): M = a bᵀ, a = F⁺ − F⁻ = g(u⁺ − u⁻), b = ∇H.
struct Samples {
    n: usize,
    plus: Vec<Vec<f64>>,
    minus: Vec<Vec<f64>>,
    sigma: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Points per axis for n states: the LMIs of n ≥ 3 are solved by cuts, so fewer of them.
fn per_axis(n: usize, grid: usize) -> usize {
    match n {
        0..=2 => grid.clamp(5, 201),
        3 => grid.clamp(5, 9),
        _ => grid.clamp(4, 5),
    }
}

fn sample(sys: &System, per: usize) -> Samples {
    let n = sys.n;
    let pts = sample_regions(sys, per, 1.0e5);
    let mut ev = sys.evaluator();
    let (mut plus, mut minus, mut sigma) = (Vec::new(), Vec::new(), Vec::new());
    let mut j = vec![0.0; n * n];
    let (mut fp, mut fm, mut u) = (vec![0.0; n], vec![0.0; n], vec![0.0; sys.m]);
    for x in pts.plus.iter().chain(pts.sigma.iter().map(|(x, _)| x)) {
        ev.jacobian(Loop::Plus, x, &mut j);
        plus.push(j.clone());
    }
    for x in pts.minus.iter().chain(pts.sigma.iter().map(|(x, _)| x)) {
        ev.jacobian(Loop::Minus, x, &mut j);
        minus.push(j.clone());
    }
    for (x, grad) in &pts.sigma {
        ev.field(Field::Plus, x, &mut fp, &mut u);
        ev.field(Field::Minus, x, &mut fm, &mut u);
        let a: Vec<f64> = fp.iter().zip(&fm).map(|(p, m)| p - m).collect();
        if a.iter().chain(grad).all(|v| v.is_finite()) {
            sigma.push((a, grad.clone()));
        }
    }
    Samples {
        n,
        plus,
        minus,
        sigma,
    }
}

/// Points per axis of the final check: `grid` (5 to 201), at most ~2·10⁵ points in all.
fn check_grid(n: usize, grid: usize) -> usize {
    let cap = (2e5f64.powf(1.0 / n as f64).floor() as usize).max(5);
    grid.clamp(5, 201).min(cap)
}

/// The variable of P's entry (i, j): the upper triangle row by row.
fn p_var(n: usize, i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    i * n - i * (i + 1) / 2 + j
}

/// P A + Aᵀ P + 2c P, entries affine in P's variables.
fn lyapunov(n: usize, a: &[f64], c: f64) -> SymAffine {
    SymAffine::from_fn(n, |i, j| {
        let mut row = Vec::with_capacity(2 * n + 1);
        for k in 0..n {
            // (PA)_ij = Σ_k P_ik A_kj, (AᵀP)_ij = Σ_k A_ki P_kj.
            row.push((p_var(n, i, k), a[k * n + j]));
            row.push((p_var(n, k, j), a[k * n + i]));
        }
        row.push((p_var(n, i, j), 2.0 * c));
        (row, 0.0)
    })
}

/// t·I + s·P (s = ±1), entries affine in P's variables and κ (variable `kappa`, if any).
fn shifted_p(n: usize, s: f64, t: f64, kappa: Option<usize>) -> SymAffine {
    SymAffine::from_fn(n, |i, j| {
        let mut row = vec![(p_var(n, i, j), s)];
        if i == j
            && let Some(k) = kappa
        {
            row.push((k, -1.0));
        }
        (row, if i == j { t } else { 0.0 })
    })
}

/// An orthonormal basis of the complement of b (Gram–Schmidt on the unit vectors).
fn complement(b: &[f64]) -> Vec<Vec<f64>> {
    let n = b.len();
    let nb = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    if nb == 0.0 {
        return Vec::new();
    }
    let mut basis: Vec<Vec<f64>> = vec![b.iter().map(|v| v / nb).collect()];
    for e in 0..n {
        let mut v = vec![0.0; n];
        v[e] = 1.0;
        for q in &basis {
            let d: f64 = v.iter().zip(q).map(|(a, b)| a * b).sum();
            v.iter_mut().zip(q).for_each(|(a, b)| *a -= d * b);
        }
        let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if nv > 1e-8 && basis.len() < n {
            basis.push(v.iter().map(|x| x / nv).collect());
        }
    }
    basis.split_off(1)
}

/// P a, entry k, affine in P's variables, projected on the direction e: e·(P a).
fn along(n: usize, a: &[f64], e: &[f64]) -> AffineRow {
    let mut row = Vec::new();
    for i in 0..n {
        for (j, &aj) in a.iter().enumerate() {
            let w = e[i] * aj;
            if w != 0.0 {
                row.push((p_var(n, i, j), w));
            }
        }
    }
    (row, 0.0)
}

/// P and κ when the conditions are feasible at rate c on the samples.
fn feasible(s: &Samples, c: f64) -> Option<(Vec<f64>, f64)> {
    let n = s.n;
    let vars = n * (n + 1) / 2;
    let kappa = vars;
    // Each distinct Jacobian once (a linear part repeats; duplicate cones slow the solver
    // and make its systems degenerate).
    let mut seen = std::collections::HashSet::new();
    let mut lmis: Vec<SymAffine> = s
        .plus
        .iter()
        .chain(&s.minus)
        .filter(|a| seen.insert(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>()))
        .map(|a| lyapunov(n, a, c))
        .collect();
    let mut base = ConeProgram::new();
    for (a, b) in &s.sigma {
        if n == 2 {
            // A 2×2 LMI is exact as a cone.
            let m: Vec<f64> = (0..4).map(|k| a[k / 2] * b[k % 2]).collect();
            lmis.push(lyapunov(n, &m, 0.0));
        } else {
            // (Pa) bᵀ + b (Pa)ᵀ ⪯ 0 iff Pa = −t b, t ≥ 0: exact equalities and one row.
            for e in complement(b) {
                base.zero(along(n, a, &e));
            }
            let (row, k) = along(n, a, b);
            base.nonneg(&[(row.into_iter().map(|(j, v)| (j, -v)).collect(), k)]);
        }
    }
    // I − P ⪯ 0, P − κ I ⪯ 0, κ ≤ 1e6.
    lmis.push(shifted_p(n, -1.0, 1.0, None));
    lmis.push(shifted_p(n, 1.0, 0.0, Some(kappa)));
    base.nonneg(&[(vec![(kappa, -1.0)], 1e6)]);
    let mut q = vec![0.0; vars + 1];
    q[kappa] = 1.0;
    let opts = LmiOptions {
        tolerance: 0.0,
        tighten: 1e-6 * c.abs().max(1.0),
        max_rounds: 60,
    };
    let sol = lmi::minimise(&base, &lmis, vars + 1, &q, &opts).ok()?;
    Some((sol.x[..vars].to_vec(), sol.x[kappa]))
}

/// P as rows from its variables. Entries below 10⁻⁹ of the largest are the solver's
/// rounding of a zero (Σ's equalities ask P g ∥ ∇H exactly, which the certificate can only
/// prove for an exact zero): they are set to 0; the final check judges the P written.
fn p_rows(n: usize, p: &[f64]) -> Vec<Vec<f64>> {
    let largest = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| p[p_var(n, i, j)])
                .map(|v| if v.abs() <= 1e-9 * largest { 0.0 } else { v })
                .collect()
        })
        .collect()
}

/// Searches P for the scenario with its u±, maximising the rate on a sampling of C_d
/// (`grid` points per axis for n = 2; at most 9 for n = 3 and 5 for n ≥ 4).
pub fn search_metric(sc: &Scenario, grid: usize) -> Result<MetricSearch, MetricError> {
    let n = sc.n();
    if n < 2 {
        return Err(MetricError::Dimension(n));
    }
    let mut sc = sc.clone();
    sc.measure.norm = NormKind::Two;
    sc.measure.weights = None;
    let c_bar = sc.measure.c_bar;
    let mut rounds = 0;
    let mut best = None;
    // The bisection stops at this width (n ≥ 3: each step is a cutting-plane solve).
    let width = if n == 2 { 1e-6 } else { 1e-3 } * c_bar.abs().max(1.0);
    for _ in 0..3 {
        rounds += 1;
        let sys = System::new(&sc).map_err(|e| MetricError::Scenario(e.to_string()))?;
        let s = sample(&sys, per_axis(n, grid));
        // P = I is feasible (without Σ) at rate −max μ2: start below that.
        let worst = s
            .plus
            .iter()
            .chain(&s.minus)
            .map(|a| mu_plain(NormKind::Two, a, n))
            .fold(0.0f64, f64::max);
        let (mut lo, mut hi) = (
            (-10.0 * c_bar.abs().max(1.0)).min(-worst - 1.0),
            10.0 * c_bar.abs().max(1.0),
        );
        let mut found = feasible(&s, lo).map(|p| (lo, p));
        if found.is_none() {
            let without_sigma = Samples {
                n,
                plus: s.plus.clone(),
                minus: s.minus.clone(),
                sigma: Vec::new(),
            };
            if feasible(&without_sigma, lo).is_some() {
                return Err(MetricError::Sigma);
            }
            return Err(MetricError::Infeasible(lo));
        }
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            match feasible(&s, mid) {
                Some(p) => {
                    lo = mid;
                    found = Some((mid, p));
                }
                None => hi = mid,
            }
            if hi - lo < width {
                break;
            }
        }
        let (mut rate, (mut p, mut kappa)) = found.expect("checked above");
        // Right at the supremum the best P is ill-conditioned; 1% below it is not.
        let backoff = rate - 0.01 * rate.abs().max(0.1);
        if let Some((p2, k2)) = feasible(&s, backoff) {
            (rate, p, kappa) = (backoff, p2, k2);
        }
        let pm = p_rows(n, &p);
        let Ok(norm) = Norm::metric(&pm) else {
            return Err(MetricError::NotDefinite);
        };
        // The rate said is the one of the P written (its zeros set), on the samples.
        let written = s
            .plus
            .iter()
            .chain(&s.minus)
            .map(|a| -norm.mu(a, n))
            .fold(f64::INFINITY, f64::min);
        let rate = rate.min(written);
        let prev = sc.measure.metric.clone();
        sc.measure.metric = Some(pm.clone());
        best = Some((
            rate,
            pm.clone(),
            kappa,
            [s.plus.len(), s.minus.len(), s.sigma.len()],
        ));
        // With a typed H the regions do not depend on P: one round is the answer.
        if sc.switching.trim() != "auto" || prev.as_ref() == Some(&pm) {
            break;
        }
    }
    let (rate, p, kappa, points) = best.expect("at least one round");
    let sys = System::new(&sc).map_err(|e| MetricError::Scenario(e.to_string()))?;
    Ok(MetricSearch {
        p,
        rate,
        condition: kappa,
        points,
        rounds,
        check: check_conditions(&sys, check_grid(n, grid)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_3_state_non_normal_chain_gets_a_metric_near_its_spectral_abscissa() {
        // A = [[-1, 10, 0], [0, -2, 5], [0, 0, -3]]: μ2(A) > 0, eigenvalues −1, −2, −3; every
        // rate below 1 is reachable with a suitable P (a Lyapunov equation's solution).
        let sc = Scenario::from_toml(
            r#"
states = ["x1", "x2", "x3"]
f = ["-x1 + 10*x2", "-2*x2 + 5*x3", "-3*x3"]
switching = "-1"
[measure]
norm = "2"
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
x3 = [-1.0, 1.0]
"#,
        )
        .unwrap();
        let a = [-1.0, 10.0, 0.0, 0.0, -2.0, 5.0, 0.0, 0.0, -3.0];
        assert!(mu_plain(NormKind::Two, &a, 3) > 0.0);
        let r = search_metric(&sc, 5).unwrap();
        assert!(r.rate > 0.97 && r.rate <= 1.0 + 1e-6, "{r:?}");
        assert!(r.check.holds, "{r:?}");
        // P is a metric and proves the rate at the (constant) Jacobian: μ_P(A) ≤ −rate.
        let norm = Norm::metric(&r.p).unwrap();
        assert!(norm.mu(&a, 3) <= -r.rate + 1e-6, "{}", norm.mu(&a, 3));
    }

    #[test]
    fn metric_for_a_non_normal_linear_system_reaches_its_spectral_abscissa() {
        // A = [[-1, 10], [0, -2]]: μ2(A) ≈ 3.6 > 0 although the eigenvalues are −1, −2. With
        // a suitable P every rate c < 1 (the spectral abscissa bound) is reachable.
        let sc = Scenario::from_toml(
            r#"
states = ["x1", "x2"]
f = ["-x1 + 10*x2", "-2*x2"]
switching = "-1"
[measure]
norm = "2"
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
        )
        .unwrap();
        let r = search_metric(&sc, 5).unwrap();
        assert!(r.rate > 0.98 && r.rate <= 1.0 + 1e-6, "{r:?}");
        assert!(r.condition < 1e4, "{r:?}");
        assert!(r.check.holds);
    }
}
