//! Σ's vertices classified by what the flow does there ([`SigmaKind`]: crossing, attractive
//! or repulsive sliding), from σ± = ∇H·F± ([`crate::core::model::sigma_pm`]).

use super::grid::Slice;
use crate::core::model::sigma_pm::{self, OnSigma};
use crate::core::model::system::{Field, System};

/// What the flow does at a point of Σ, from σ± = ∇H·F± (F⁺ acts where H > 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SigmaKind {
    /// σ⁺σ⁻ > 0: both fields point the same way across Σ.
    Crossing,
    /// σ⁺ ≤ 0 ≤ σ⁻: both fields point towards Σ (Filippov sliding).
    AttractiveSliding,
    /// σ⁺ ≥ 0 ≥ σ⁻ (not crossing): both point away; solutions are not unique there.
    RepulsiveSliding,
}

impl SigmaKind {
    /// The class of a point with σ⁺ = `sp`, σ⁻ = `sm`, by their exact signs: the points
    /// are Σ's polyline vertices, interpolated on the map's grid, not states the flow
    /// reached, so no tolerance around zero is meaningful here (the simulator's is
    /// relative to a root it located; see `sim::events`).
    pub fn of(sp: f64, sm: f64) -> Self {
        match sigma_pm::classify(sp, sm, 0.0) {
            OnSigma::CrossesToPlus | OnSigma::CrossesToMinus => Self::Crossing,
            OnSigma::AttractiveSliding => Self::AttractiveSliding,
            OnSigma::RepulsiveSliding => Self::RepulsiveSliding,
        }
    }
}

/// Classifies Σ vertices by σ± = grad H·F±.
pub fn classify_sigma(sys: &System, slice: &Slice, sigma: &[Vec<[f64; 2]>]) -> Vec<Vec<SigmaKind>> {
    let mut ev = sys.evaluator();
    let n = sys.n;
    let (mut fp, mut fm, mut u, mut g) =
        (vec![0.0; n], vec![0.0; n], vec![0.0; sys.m], vec![0.0; n]);
    sigma
        .iter()
        .map(|line| {
            line.iter()
                .map(|p| {
                    let mut x = slice.base.clone();
                    x[slice.ax] = p[0];
                    x[slice.ay] = p[1];
                    ev.field(Field::Plus, &x, &mut fp, &mut u);
                    ev.field(Field::Minus, &x, &mut fm, &mut u);
                    ev.grad_h(&x, &mut g);
                    let (sp, sm) = sigma_pm::sigmas(&g, &fp, &fm);
                    SigmaKind::of(sp, sm)
                })
                .collect()
        })
        .collect()
}
