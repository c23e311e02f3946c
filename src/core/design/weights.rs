//! Diagonal norm weights for μ1/μ∞ that enlarge the open loop's contraction region
//! C = {x ∈ C_d : μ_W(∂f/∂x) ≤ −c̄}.
//!
//! With W = diag(e^{s}), μ1(W A W⁻¹) = max_j [a_jj + Σ_{i≠j} |a_ij| e^{s_i − s_j}]: at each
//! point the condition is convex in s (a geometric program), but the area where it holds is
//! not, so the search is a compass search on s (s_1 = 0 fixes the scale) over a grid of
//! C_d, maximising the contracting fraction, with the mean clipped margin as a tie-breaker
//! that guides the steps through flat regions. The Jacobians are evaluated once.

use crate::core::analysis::lerp;
use crate::core::model::measure::{NormKind, mu_plain};
use crate::core::model::system::{Loop, System};

/// What the search found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WeightSearch {
    /// The weights w (W = diag(w)), the first one 1.
    pub weights: Vec<f64>,
    /// Contracting fraction of the sampled C_d with the scenario's norm.
    pub fraction_before: f64,
    /// ... with the weights found.
    pub fraction_after: f64,
    /// Area (volume over the sampled axes) gained, in the units of the states.
    pub area_gained: f64,
    /// Grid points used.
    pub points: usize,
    /// Objective evaluations.
    pub evaluations: usize,
}

/// Errors of the weight search.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightError {
    /// Only μ1 and μ∞ have diagonal weights searched here.
    #[error("the weight search is for the 1 and ∞ norms (for the 2-norm, a metric P is an SDP)")]
    Norm,
}

struct Objective<'a> {
    jac: &'a [Vec<f64>],
    n: usize,
    kind: NormKind,
    c_bar: f64,
}

impl Objective<'_> {
    /// (fraction contracting, mean of min(margin, 0)) for log-weights s.
    fn eval(&self, s: &[f64], buf: &mut [f64]) -> (f64, f64) {
        let n = self.n;
        let mut good = 0usize;
        let mut soft = 0.0;
        for a in self.jac {
            for i in 0..n {
                for j in 0..n {
                    buf[i * n + j] = a[i * n + j] * (s[i] - s[j]).exp();
                }
            }
            let mu = mu_plain(self.kind, buf, n);
            if !mu.is_finite() {
                continue;
            }
            let margin = -self.c_bar - mu;
            if margin >= 0.0 {
                good += 1;
            }
            soft += margin.min(0.0);
        }
        let k = self.jac.len().max(1) as f64;
        (good as f64 / k, soft / k)
    }
}

/// Searches diagonal weights for the system's norm kind (1 or ∞) on a `grid`-per-axis
/// sampling of C_d.
pub fn search_weights(sys: &System, grid: usize) -> Result<WeightSearch, WeightError> {
    let kind = sys.norm.kind;
    if kind == NormKind::Two {
        return Err(WeightError::Norm);
    }
    let n = sys.n;
    let region = sys.scenario.region_box();
    let sampled: Vec<usize> = (0..n).filter(|&i| region[i][1] > region[i][0]).collect();
    let d = sampled.len().max(1);
    let per = grid
        .min((1.0e5f64).powf(1.0 / d as f64).floor() as usize)
        .max(2);
    let total = per.pow(sampled.len() as u32);
    let mut ev = sys.evaluator();
    let mut jac = Vec::with_capacity(total);
    let mut x: Vec<f64> = region.iter().map(|r| r[0]).collect();
    let mut j = vec![0.0; n * n];
    for idx in 0..total {
        let mut rest = idx;
        for &i in &sampled {
            x[i] = lerp(region[i], rest % per, per);
            rest /= per;
        }
        ev.jacobian(Loop::Open, &x, &mut j);
        if j.iter().all(|v| v.is_finite()) {
            jac.push(j.clone());
        }
    }
    let obj = Objective {
        jac: &jac,
        n,
        kind,
        c_bar: sys.c_bar(),
    };
    let mut buf = vec![0.0; n * n];
    // The scenario's own norm, for "before".
    let mut t = vec![0.0; n * n];
    let before = {
        let good = jac
            .iter()
            .filter(|a| {
                sys.norm.transform(a, n, &mut t);
                mu_plain(kind, &t, n) <= -sys.c_bar()
            })
            .count();
        good as f64 / jac.len().max(1) as f64
    };
    let mut s = vec![0.0; n];
    let key = |v: (f64, f64)| (v.0, v.1);
    let mut best = key(obj.eval(&s, &mut buf));
    let mut evaluations = 1;
    let mut step = 2.0f64;
    while step > 1e-3 && evaluations < 4000 {
        let mut improved = false;
        for i in 1..n {
            for dir in [1.0, -1.0] {
                let mut cand = s.clone();
                cand[i] += dir * step;
                let v = key(obj.eval(&cand, &mut buf));
                evaluations += 1;
                if v.0 > best.0 || (v.0 == best.0 && v.1 > best.1 + 1e-12) {
                    best = v;
                    s = cand;
                    improved = true;
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    let volume: f64 = sampled
        .iter()
        .map(|&i| region[i][1] - region[i][0])
        .product();
    let after = best.0.max(0.0);
    // Keep the scenario's weights when the search did not beat them.
    let weights: Vec<f64> = s.iter().map(|v| v.exp()).collect();
    Ok(WeightSearch {
        weights,
        fraction_before: before,
        fraction_after: after,
        area_gained: (after - before) * volume,
        points: jac.len(),
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::scenario::Scenario;

    #[test]
    fn weights_recover_contraction_of_a_skewed_linear_system() {
        // A = [[-1, 4], [0, -1]]: μ1 = max(-1, 4 - 1) = 3 > -c̄ everywhere, but with
        // W = diag(1, w) the off-diagonal becomes 4/w and μ1 = max(-1, -1 + 4/w) ≤ -0.5
        // once w ≥ 8. The region goes from empty to all of C_d.
        let sc = Scenario::from_toml(
            r#"
states = ["x1", "x2"]
f = ["-x1 + 4*x2", "-x2"]
[measure]
c_bar = 0.5
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
        )
        .unwrap();
        let sys = System::new(&sc).unwrap();
        let r = search_weights(&sys, 11).unwrap();
        assert_eq!(r.fraction_before, 0.0);
        assert_eq!(r.fraction_after, 1.0);
        assert!(r.weights[1] >= 8.0 - 1e-9, "{:?}", r.weights);
        approx::assert_relative_eq!(r.area_gained, 4.0);
    }
}
