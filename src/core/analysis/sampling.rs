//! Pointwise reports (`measure` at one point) and samples of C_d sorted by region.

use super::grid::lerp;
use super::regions::{Region, classify, sigma_on_edge};
use crate::core::model::measure::NormKind;
use crate::core::model::system::{Loop, System};
use serde::Serialize;

/// What `measure` reports at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointReport {
    /// The point.
    pub point: Vec<f64>,
    /// "1", "2" or "inf".
    pub norm: NormKind,
    /// μ(∂f/∂x).
    pub mu_open_loop: f64,
    /// μ(∂F⁺/∂x).
    pub mu_plus: f64,
    /// μ(∂F⁻/∂x).
    pub mu_minus: f64,
    /// H(x).
    #[serde(rename = "H")]
    pub h: f64,
    /// S+, S- or Sigma.
    pub region: Region,
    /// Active branch of the measure in H (column for μ1, row for μ∞), when H is automatic.
    pub branch: Option<usize>,
    /// Whether two branches tie there.
    pub branch_ambiguous: bool,
    /// ∂f/∂x.
    pub jacobian_open_loop: Vec<Vec<f64>>,
    /// ∂F⁺/∂x.
    pub jacobian_plus: Vec<Vec<f64>>,
    /// ∂F⁻/∂x.
    pub jacobian_minus: Vec<Vec<f64>>,
}

/// Evaluates everything `measure` prints at one point.
pub fn measure_at(sys: &System, x: &[f64]) -> PointReport {
    let n = sys.n;
    let mut ev = sys.evaluator();
    let mut mats = Vec::new();
    let mut mus = Vec::new();
    for l in [Loop::Open, Loop::Plus, Loop::Minus] {
        let mut j = vec![0.0; n * n];
        ev.jacobian(l, x, &mut j);
        mus.push(sys.norm.mu(&j, n));
        mats.push(j.chunks(n).map(<[f64]>::to_vec).collect::<Vec<_>>());
    }
    let hv = ev.h(x);
    PointReport {
        point: x.to_vec(),
        norm: sys.norm.kind,
        mu_open_loop: mus[0],
        mu_plus: mus[1],
        mu_minus: mus[2],
        h: hv.h,
        region: classify(hv.h, 1.0),
        branch: hv.branch.map(|b| b.index),
        branch_ambiguous: hv.branch.is_some_and(|b| b.ambiguous),
        jacobian_open_loop: mats[0].clone(),
        jacobian_plus: mats[1].clone(),
        jacobian_minus: mats[2].clone(),
    }
}

/// Points of a grid of C_d sorted by region: S̄⁺ (H ≥ 0), S̄⁻ (H ≤ 0), and Σ with ∇H there
/// (grid points with H = 0 and the crossings of grid edges, found by bisection).
#[derive(Debug, Clone, Default)]
pub struct RegionSamples {
    /// Points with H ≥ 0 (to 1e-12).
    pub plus: Vec<Vec<f64>>,
    /// Points with H ≤ 0 (to 1e-12).
    pub minus: Vec<Vec<f64>>,
    /// Points of Σ and ∇H at each.
    pub sigma: Vec<(Vec<f64>, Vec<f64>)>,
}

/// Samples C_d on `per_axis` points per sampled axis, fewer when that would exceed
/// `max_points` in all.
pub fn sample_regions(sys: &System, per_axis: usize, max_points: f64) -> RegionSamples {
    let n = sys.n;
    let region = sys.scenario.region_box();
    let sampled: Vec<usize> = (0..n).filter(|&i| region[i][1] > region[i][0]).collect();
    let d = sampled.len().max(1);
    let per = per_axis
        .min(max_points.powf(1.0 / d as f64).floor() as usize)
        .max(2);
    let dims: Vec<usize> = (0..n)
        .map(|i| if sampled.contains(&i) { per } else { 1 })
        .collect();
    let total: usize = dims.iter().product();
    let at = |ix: &[usize]| -> Vec<f64> {
        (0..n)
            .map(|i| {
                if dims[i] == 1 {
                    region[i][0]
                } else {
                    lerp(region[i], ix[i], dims[i])
                }
            })
            .collect()
    };
    let mut ev = sys.evaluator();
    let tol = 1e-12;
    let mut plus = Vec::new();
    let mut minus = Vec::new();
    let mut sigma = Vec::new();
    let mut grad = vec![0.0; n];
    for idx in 0..total {
        let mut rest = idx;
        let ix: Vec<usize> = dims
            .iter()
            .map(|&d| {
                let v = rest % d;
                rest /= d;
                v
            })
            .collect();
        let x = at(&ix);
        let h = ev.h_value(&x);
        if !h.is_finite() {
            continue;
        }
        if h >= -tol {
            plus.push(x.clone());
        }
        if h <= tol {
            minus.push(x.clone());
        }
        if h.abs() <= tol {
            // A grid point on Σ itself (the edge search below skips exact zeros).
            ev.grad_h(&x, &mut grad);
            if grad.iter().all(|v| v.is_finite()) {
                sigma.push((x.clone(), grad.clone()));
            }
        }
        for i in 0..n {
            if ix[i] + 1 >= dims[i] {
                continue;
            }
            let mut jx = ix.clone();
            jx[i] += 1;
            let y = at(&jx);
            if let Some(s) = sigma_on_edge(&mut ev, &x, &y, h) {
                ev.grad_h(&s, &mut grad);
                if grad.iter().all(|v| v.is_finite()) {
                    sigma.push((s, grad.clone()));
                }
            }
        }
    }
    RegionSamples { plus, minus, sigma }
}
