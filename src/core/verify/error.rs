//! The errors of setting up a proof on boxes, shared by the certificate, the guard,
//! invariance and robustness (so that none imports another just for its error).

/// Errors setting up a certification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CertifyError {
    /// The automatic H with μ2 in n ≥ 3 is λmax of a matrix, not a max of expressions: the
    /// certificate encloses it by eigenvalue bounds, the checks that need H's branches
    /// (Nagumo's condition on faces, the disturbance tube) refuse it.
    #[error(
        "this check needs the automatic H for the 2-norm as a max of expressions, and for n = {0} it is λmax of a matrix (no closed form); type H as an expression or use the 1 or ∞ norm"
    )]
    AutoH2(usize),
    /// The box has an infinite or reversed side.
    #[error("C_d must be a bounded box: state {state} has range [{lo}, {hi}]")]
    Unbounded {
        /// The state's name.
        state: String,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// A box with the wrong number of sides.
    #[error(
        "the box has {got} sides; it needs {expected} (the states, then the uncertain parameters)"
    )]
    Dimension {
        /// States plus uncertain parameters.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// δ not positive-or-zero and finite.
    #[error("delta must be finite and ≥ 0, got {0}")]
    Delta(f64),
    /// Theorem 3 proves a positive rate: c̄ − δ must be > 0.
    #[error(
        "the certified rate c̄ − δ = {c_bar} − {delta} must be positive (Theorem 3 needs c > 0)"
    )]
    Rate {
        /// c̄.
        c_bar: f64,
        /// δ.
        delta: f64,
    },
}
