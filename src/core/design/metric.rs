//! A metric P ≻ 0 for the 2-norm |x|_P = sqrt(xᵀ P x) in n = 2, by second-order cones.
//!
//! With u± fixed, the conditions in the metric P are linear matrix inequalities in P:
//! P A⁺ + A⁺ᵀ P + 2c P ⪯ 0 at the sampled points of S̄⁺ (A⁺ = ∂F⁺/∂x), the same with A⁻
//! on S̄⁻, and P M + Mᵀ P ⪯ 0 on Σ (M = g (u⁺ − u⁻) ∇Hᵀ: μ_P(M) ≤ 0). For 2×2 matrices
//! each LMI S ⪯ 0 is the cone −tr S ≥ ‖(s11 − s22, 2 s12)‖, and I ⪯ P ⪯ κ I bounds the
//! condition number. The largest c is found by bisection on feasibility; among feasible P
//! the one with the smallest κ is returned.
//!
//! The regions S± and ∇H come from the scenario's H. When H is the automatic μ(∂f/∂x) + c̄,
//! it depends on the norm itself, so the regions are re-sampled with the new P and the
//! program solved again (a few rounds); the final check with the metric found says whether
//! the conditions hold for the H it induces.

use crate::core::analysis::{ConditionsReport, check_conditions, sample_regions};
use crate::core::design::cone::{AffineRow, ConeProgram};
use crate::core::model::measure::Norm;
use crate::core::model::measure::NormKind;
use crate::core::model::scenario::Scenario;
use crate::core::model::system::{Field, Loop, System};

/// What the metric search found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MetricSearch {
    /// P, row-major 2×2.
    pub p: [[f64; 2]; 2],
    /// The rate proved on the samples.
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
    /// Only n = 2 (n = 1 has no metric to choose).
    #[error(
        "the metric search is for n = 2 (a 2×2 LMI is a second-order cone); for n = {0} it is not built yet (the synthesis solves n ≥ 3 LMIs by cutting planes, the metric search does not use them)"
    )]
    Dimension(usize),
    /// No P works even for c = c_min.
    #[error("no metric P makes the conditions hold on the samples, even at rate {0}")]
    Infeasible(f64),
    /// Conditions 1 and 2 alone are feasible, condition 3 is not.
    #[error(
        "no metric P satisfies condition 3 on Σ: μ_P(g(u⁺−u⁻)∇Hᵀ) = 0 for a rank-one jump needs P·g(u⁺−u⁻) parallel to −∇H at every point of Σ (conditions 1 and 2 alone are feasible)"
    )]
    Sigma,
    /// The scenario does not compile.
    #[error("{0}")]
    Scenario(String),
}

struct Samples {
    plus: Vec<[f64; 4]>,
    minus: Vec<[f64; 4]>,
    sigma: Vec<[f64; 4]>,
}

/// The Jacobians on S̄⁺ and S̄⁻ (Σ points count for both) and the jumps g(u⁺ − u⁻)∇Hᵀ on Σ.
fn sample(sys: &System, per: usize) -> Samples {
    let pts = sample_regions(sys, per, 1.0e5);
    let mut ev = sys.evaluator();
    let (mut plus, mut minus, mut sigma) = (Vec::new(), Vec::new(), Vec::new());
    let mut j = [0.0; 4];
    let (mut fp, mut fm, mut u) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; sys.m]);
    for x in pts.plus.iter().chain(pts.sigma.iter().map(|(x, _)| x)) {
        ev.jacobian(Loop::Plus, x, &mut j);
        plus.push(j);
    }
    for x in pts.minus.iter().chain(pts.sigma.iter().map(|(x, _)| x)) {
        ev.jacobian(Loop::Minus, x, &mut j);
        minus.push(j);
    }
    for (x, grad) in &pts.sigma {
        ev.field(Field::Plus, x, &mut fp, &mut u);
        ev.field(Field::Minus, x, &mut fm, &mut u);
        let m = [
            (fp[0] - fm[0]) * grad[0],
            (fp[0] - fm[0]) * grad[1],
            (fp[1] - fm[1]) * grad[0],
            (fp[1] - fm[1]) * grad[1],
        ];
        if m.iter().all(|v| v.is_finite()) {
            sigma.push(m);
        }
    }
    Samples { plus, minus, sigma }
}

/// Variables: p11, p12, p22, κ. Returns P and κ when feasible at rate c.
fn feasible(s: &Samples, c: f64) -> Option<([f64; 3], f64)> {
    let var = |j: usize, v: f64| -> AffineRow { (vec![(j, v)], 0.0) };
    // P A + Aᵀ P + 2c P with P = [[p11, p12], [p12, p22]], entries affine in (p11, p12, p22):
    // (PA)_11 = p11 a11 + p12 a21, (PA)_12 = p11 a12 + p12 a22,
    // (PA)_21 = p12 a11 + p22 a21, (PA)_22 = p12 a12 + p22 a22.
    let sym_pa = |a: &[f64; 4], c2: f64| -> [AffineRow; 3] {
        let (a11, a12, a21, a22) = (a[0], a[1], a[2], a[3]);
        [
            (vec![(0, 2.0 * a11 + c2), (1, 2.0 * a21)], 0.0),
            (vec![(0, a12), (1, a11 + a22 + c2), (2, a21)], 0.0),
            (vec![(1, 2.0 * a12), (2, 2.0 * a22 + c2)], 0.0),
        ]
    };
    let mut cp = ConeProgram::new();
    for a in s.plus.iter().chain(&s.minus) {
        let [s11, s12, s22] = sym_pa(a, 2.0 * c);
        cp.nsd2(&s11, &s12, &s22);
    }
    for m in &s.sigma {
        let [s11, s12, s22] = sym_pa(m, 0.0);
        cp.nsd2(&s11, &s12, &s22);
    }
    // I − P ⪯ 0 (P ⪰ I).
    cp.nsd2(
        &(vec![(0, -1.0)], 1.0),
        &var(1, -1.0),
        &(vec![(2, -1.0)], 1.0),
    );
    // P − κ I ⪯ 0, κ the 4th variable.
    cp.nsd2(
        &(vec![(0, 1.0), (3, -1.0)], 0.0),
        &var(1, 1.0),
        &(vec![(2, 1.0), (3, -1.0)], 0.0),
    );
    // κ ≤ 1e6.
    cp.nonneg(&[(vec![(3, -1.0)], 1e6)]);
    let x = cp.minimise(4, &[0.0, 0.0, 0.0, 1.0]).ok()?;
    Some(([x[0], x[1], x[2]], x[3]))
}

/// Searches P for the scenario (n = 2) with its u±, maximising the rate on a `grid`²
/// sampling of C_d.
pub fn search_metric(sc: &Scenario, grid: usize) -> Result<MetricSearch, MetricError> {
    if sc.n() != 2 {
        return Err(MetricError::Dimension(sc.n()));
    }
    let mut sc = sc.clone();
    sc.measure.norm = NormKind::Two;
    sc.measure.weights = None;
    let c_bar = sc.measure.c_bar;
    let mut rounds = 0;
    let mut best = None;
    for _ in 0..3 {
        rounds += 1;
        let sys = System::new(&sc).map_err(|e| MetricError::Scenario(e.to_string()))?;
        let s = sample(&sys, grid.clamp(5, 201));
        // Bisection on c in [c_lo, c_hi].
        // P = I is feasible (without Σ) at rate −max μ2: start below that.
        let worst = s
            .plus
            .iter()
            .chain(&s.minus)
            .map(|a| crate::core::model::measure::mu2(a, 2))
            .fold(0.0f64, f64::max);
        let (mut lo, mut hi) = (
            (-10.0 * c_bar.abs().max(1.0)).min(-worst - 1.0),
            10.0 * c_bar.abs().max(1.0),
        );
        let mut found = feasible(&s, lo).map(|p| (lo, p));
        if found.is_none() {
            let without_sigma = Samples {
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
            if hi - lo < 1e-6 * c_bar.abs().max(1.0) {
                break;
            }
        }
        let (mut rate, (mut p, mut kappa)) = found.expect("checked above");
        // Right at the supremum the best P is ill-conditioned; 1% below it is not.
        let backoff = rate - 0.01 * rate.abs().max(0.1);
        if let Some((p2, k2)) = feasible(&s, backoff) {
            (rate, p, kappa) = (backoff, p2, k2);
        }
        let pm = vec![vec![p[0], p[1]], vec![p[1], p[2]]];
        if Norm::metric(&pm).is_err() {
            return Err(MetricError::Infeasible(rate));
        }
        let prev = sc.measure.metric.clone();
        sc.measure.metric = Some(pm.clone());
        best = Some((rate, p, kappa, [s.plus.len(), s.minus.len(), s.sigma.len()]));
        // With a typed H the regions do not depend on P: one round is the answer.
        if sc.switching.trim() != "auto" || prev.as_ref() == Some(&pm) {
            break;
        }
    }
    let (rate, p, kappa, points) = best.expect("at least one round");
    let sys = System::new(&sc).map_err(|e| MetricError::Scenario(e.to_string()))?;
    Ok(MetricSearch {
        p: [[p[0], p[1]], [p[1], p[2]]],
        rate,
        condition: kappa,
        points,
        rounds,
        check: check_conditions(&sys, grid.clamp(5, 201)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
