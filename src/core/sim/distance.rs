//! The distance between two simulated trajectories and Theorem 1's bound K e^{−ct}|x₀ − y₀|.

use crate::core::model::measure::NormKind;
use serde::Serialize;

use super::Trajectory;
use crate::core::model::measure::Norm;

/// Distance between two trajectories and the bound of Theorem 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distance {
    /// Common sample times (s).
    pub t: Vec<f64>,
    /// |x(t) − y(t)| in the scenario's norm.
    pub value: Vec<f64>,
    /// Norm name.
    pub norm: NormKind,
}

/// The bound K e^{−ct}|x0 − y0| and the first time it is violated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bound {
    /// Overshoot constant (1 when the distance is measured in the norm of the measure).
    #[serde(rename = "K")]
    pub k: f64,
    /// Rate c.
    pub c: f64,
    /// First sample time where |x − y| > K e^{−ct}|x0 − y0| (with 1e-9 relative slack).
    pub violated_at: Option<f64>,
    /// Rate fitted by least squares to log|x − y| (None when too few usable samples).
    pub fitted_rate: Option<f64>,
}

/// Compares two trajectories on their common samples.
pub fn distance_and_bound(
    a: &Trajectory,
    b: &Trajectory,
    norm: &Norm,
    c: f64,
) -> (Distance, Bound) {
    let len = a.t.len().min(b.t.len());
    let mut t = Vec::with_capacity(len);
    let mut value = Vec::with_capacity(len);
    let mut diff = vec![0.0; a.initial.len()];
    for i in 0..len {
        for (d, (p, q)) in diff.iter_mut().zip(a.states[i].iter().zip(&b.states[i])) {
            *d = p - q;
        }
        t.push(a.t[i]);
        value.push(norm.norm_vec(&diff));
    }
    let d0 = value.first().copied().unwrap_or(0.0);
    let mut violated_at = None;
    for i in 0..len {
        let bound = d0 * (-c * t[i]).exp();
        if value[i] > bound * (1.0 + 1e-9) + 1e-14 * d0 {
            violated_at = Some(t[i]);
            break;
        }
    }
    // Least-squares slope of log distance (where above round-off).
    let floor = 1e-12 * d0.max(1e-300);
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(&value)
        .filter(|(_, v)| **v > floor && v.is_finite())
        .map(|(t, v)| (*t, v.ln()))
        .collect();
    let fitted_rate = if pts.len() >= 3 {
        let nn = pts.len() as f64;
        let mt = pts.iter().map(|p| p.0).sum::<f64>() / nn;
        let ml = pts.iter().map(|p| p.1).sum::<f64>() / nn;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
        if sxx > 0.0 { Some(-sxy / sxx) } else { None }
    } else {
        None
    };
    (
        Distance {
            t,
            value,
            norm: norm.kind,
        },
        Bound {
            k: 1.0,
            c,
            violated_at,
            fitted_rate,
        },
    )
}
