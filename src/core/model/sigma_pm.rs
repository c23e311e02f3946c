//! What the flow does on Σ (H = 0), from σ± = ∇H·F±, the components of F⁺ and F⁻ along
//! the normal of Σ (F⁺ acts where H > 0): both positive or both negative, the solution
//! crosses; σ⁺ ≤ 0 ≤ σ⁻, both fields point at Σ and the solution slides on it (Filippov);
//! otherwise both point away and solutions are not unique.
//!
//! The one definition of σ± and of its classification, for the analysis (Σ drawn by class)
//! and the simulator (the mode after an arrival on Σ); each passes its own tolerance.

/// σ± = ∇H·F± from ∇H and F± at one point.
pub fn sigmas(grad: &[f64], fp: &[f64], fm: &[f64]) -> (f64, f64) {
    let sp: f64 = grad.iter().zip(fp).map(|(g, f)| g * f).sum();
    let sm: f64 = grad.iter().zip(fm).map(|(g, f)| g * f).sum();
    (sp, sm)
}

/// The class of a point of Σ by its σ±.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnSigma {
    /// σ⁺, σ⁻ > tol: the solution crosses into S⁺.
    CrossesToPlus,
    /// σ⁺, σ⁻ < −tol: the solution crosses into S⁻.
    CrossesToMinus,
    /// σ⁺ ≤ tol and σ⁻ ≥ −tol (not crossing): both fields point towards Σ, or one is
    /// tangent to it (Filippov sliding).
    AttractiveSliding,
    /// Otherwise (NaN included): both point away from Σ; solutions are not unique there.
    RepulsiveSliding,
}

/// Classifies σ⁺ = `sp`, σ⁻ = `sm` with the tolerance `tol` ≥ 0 around zero: a σ within
/// `tol` of zero counts as tangent (sliding, never crossing).
pub fn classify(sp: f64, sm: f64, tol: f64) -> OnSigma {
    if sp > tol && sm > tol {
        OnSigma::CrossesToPlus
    } else if sp < -tol && sm < -tol {
        OnSigma::CrossesToMinus
    } else if sp <= tol && sm >= -tol {
        OnSigma::AttractiveSliding
    } else {
        OnSigma::RepulsiveSliding
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_signs_decide_and_the_tolerance_widens_sliding() {
        assert_eq!(classify(1.0, 2.0, 0.0), OnSigma::CrossesToPlus);
        assert_eq!(classify(-1.0, -2.0, 0.0), OnSigma::CrossesToMinus);
        assert_eq!(classify(-1.0, 2.0, 0.0), OnSigma::AttractiveSliding);
        assert_eq!(classify(0.0, 2.0, 0.0), OnSigma::AttractiveSliding);
        assert_eq!(classify(1.0, -2.0, 0.0), OnSigma::RepulsiveSliding);
        assert_eq!(classify(f64::NAN, 1.0, 0.0), OnSigma::RepulsiveSliding);
        assert_eq!(classify(1e-13, 1.0, 1e-12), OnSigma::AttractiveSliding);
        assert_eq!(sigmas(&[1.0, 2.0], &[3.0, 4.0], &[-1.0, 0.5]), (11.0, 0.0));
    }
}
