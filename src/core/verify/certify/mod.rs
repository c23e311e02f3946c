//! Certified verification of Theorem 3's conditions on the whole box C_d by interval
//! branch-and-bound.
//!
//! The measures are built as expressions — μ1 and μ∞ as the max over columns/rows of
//! `a_jj + Σ|a_ij|` of W A W⁻¹, μ2 for n ≤ 2 by its closed form — and evaluated over boxes
//! with outward-rounded, decorated interval arithmetic ([`crate::core::expr::interval`]); μ2 for n ≥ 3
//! is enclosed from the interval symmetric part (`enclosure::sym_lambda_max`: the
//! midpoint's λmax proved by a congruence plus Weyl's bound, a Rayleigh quotient below). The
//! expressions come from [`super::measure_expressions`], the enclosures from [`super::enclosure`] and
//! the exact test of condition 3 from [`super::rank_one`]. The automatic μ2 H for n ≥ 3 is
//! λmax(S) + c̄ of the interval symmetric part, enclosed from both sides at every point of a
//! box by the same eigenvalue bounds; where a box may meet Σ it is C¹ only where λmax is
//! proved simple, with ∇H from the enclosed unit eigenvector ([`super::spectral`]). A box is
//! *certified* when, everywhere in it:
//! - H is defined and continuous, and F⁺ (F⁻) is defined and continuous wherever the box
//!   may meet S̄⁺ (S̄⁻), with its Jacobian defined (|·|, min, max, sat kinks are allowed: F±
//!   is Lipschitz and the interval of the a.e. derivative covers Clarke's gradient);
//! - μ(∂F⁺/∂x) ≤ −c where it may meet S̄⁺ (H ≥ 0 somewhere), μ(∂F⁻/∂x) ≤ −c where it may
//!   meet S̄⁻, with c = c̄ − δ;
//! - where it may meet Σ: one branch of H alone can reach 0 there (for the automatic μ2 H
//!   with n ≥ 3: its top eigenvalue is simple there), it is C¹ with a component of ∇H bounded away from 0 (0 is a regular value), and
//!   μ(g(u⁺ − u⁻)∇Hᵀ) = 0 is proved exactly from the rank-one structure (no slack: for
//!   n ≥ 2 that measure is ≥ 0, so ≤ 0 is "= 0").
//!
//! A box that fails is split along the axis that lowers the worst excess most (each axis is
//! tried). A *counterexample* is proved, not observed: a point inside S⁺ (S⁻) where the
//! measure's expressions are continuous and μ's lower bound exceeds −c, or, for condition 3,
//! a bracket of a few ulps across Σ on which H provably changes sign and μ(g(u⁺ − u⁻)∇Hᵀ)
//! is provably > 0. Boxes left at the depth or time budget, or blocked by a structural
//! [`Obstacle`], are *undecided*, and the certificate says why.
//!
//! When H is the automatic μ(∂f/∂x) + c̄ and ∂F⁻/∂x is ∂f/∂x (u⁻ does not depend on x
//! through g u⁻, e.g. u⁻ = 0), condition 2 holds by the definition of S⁻ and is not
//! re-proved box by box; the certificate says so.
//!
//! Limits, stated in the certificate's notes: constants are the f64 values the parser read
//! (0.1 is the double nearest 0.1); libm's functions are taken to be within 4 ulps; a
//! non-diagonal weight W uses its floating-point inverse, and a metric P its floating-point
//! Cholesky factor, so the norm certified is the one they define.
//!
//! Where it lives:
//! - `mod.rs` — the options, the certificate and its parts, [`Obstacle`], [`certify`];
//! - `judge` — a box's judgement: `Quantities`, compiled once, and how a box is judged;
//! - `counterexample` — where a condition seems to fail, and the proof that it does;
//! - `branch_and_bound` — the resumable [`Certifier`]: the queue of boxes, splits, leaves.
//!
//! [`CertifyError`] lives in [`super::error`] (re-exported here).

use crate::core::model::system::System;

mod branch_and_bound;
mod counterexample;
mod judge;

pub use super::error::CertifyError;
pub use branch_and_bound::Certifier;
pub(crate) use judge::Quantities;
pub(super) use judge::jump_outputs;

/// Budgets and tolerances of a certification run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CertifyOptions {
    /// The certified rate is c̄ − δ (conditions 1 and 2; condition 3 is proved exactly).
    pub delta: f64,
    /// Maximum number of bisections from the whole box to a leaf.
    pub max_depth: u32,
    /// Wall-clock budget in seconds.
    pub time_limit_secs: f64,
    /// Budget on the number of boxes evaluated.
    pub max_boxes: usize,
    /// Stop at the first proved counterexample (the verdict is then known); false maps
    /// every box within the budget, for drawing.
    pub stop_at_counterexample: bool,
}

impl Default for CertifyOptions {
    fn default() -> Self {
        Self {
            delta: 1e-6,
            max_depth: 48,
            time_limit_secs: 10.0,
            max_boxes: 2_000_000,
            stop_at_counterexample: true,
        }
    }
}

/// What a box (or the whole run) came to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// The conditions hold everywhere in it.
    Certified,
    /// A point where a condition provably fails.
    Counterexample,
    /// Neither, within the budget.
    Undecided,
}

impl Verdict {
    /// "certified", "counterexample", "undecided".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Certified => "certified",
            Self::Counterexample => "counterexample",
            Self::Undecided => "undecided",
        }
    }
}

/// A leaf box of the branch-and-bound.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeafBox {
    /// Lower corner.
    pub lo: Vec<f64>,
    /// Upper corner.
    pub hi: Vec<f64>,
    /// What was shown on it.
    pub verdict: Verdict,
    /// Number of bisections from the whole box.
    pub depth: u32,
}

/// A point where a condition provably fails.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Counterexample {
    /// The state.
    pub x: Vec<f64>,
    /// The uncertain parameters' values there, in [`System::uncertain_params`] order (empty
    /// without uncertain parameters): the plant with these values fails.
    #[serde(default)]
    pub params: Vec<f64>,
    /// Which condition (1, 2 or 3).
    pub condition: u8,
    /// A proved lower bound of μ there (for condition 3, of μ(g(u⁺ − u⁻)∇Hᵀ)).
    pub mu_lower: f64,
    /// The limit it exceeds: −c for conditions 1 and 2, 0 for condition 3.
    pub limit: f64,
    /// For condition 3: |H| at the point, which bisection put on Σ up to this (the other
    /// conditions are proved exactly at `x`).
    pub h_residual: Option<f64>,
}

/// The outcome of a certification run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Certificate {
    /// Certified if every leaf is, counterexample if one was found, undecided otherwise.
    pub verdict: Verdict,
    /// The first counterexample found.
    pub counterexample: Option<Counterexample>,
    /// Leaves, in the order they were closed.
    pub boxes: Vec<LeafBox>,
    /// Number of certified leaves.
    pub certified: usize,
    /// Number of undecided leaves (including the boxes still queued when the budget ran out).
    pub undecided: usize,
    /// Number of leaves holding a counterexample.
    pub counterexample_boxes: usize,
    /// Boxes evaluated in all.
    pub evaluated: usize,
    /// Deepest leaf.
    pub max_depth_reached: u32,
    /// The rate proved, c̄ − δ.
    pub rate: f64,
    /// Fraction of the box volume (over its sampled axes) that is certified.
    pub certified_fraction: f64,
    /// Wall-clock time.
    pub elapsed_secs: f64,
    /// Whether the time or box budget stopped the run.
    pub budget_exhausted: bool,
    /// What was assumed or shown without boxes (condition 2 by construction, norm caveats,
    /// the rate), and why boxes stayed undecided.
    pub notes: Vec<String>,
    /// Why the undecided leaves are undecided, with how many leaves each.
    pub obstacles: Vec<(Obstacle, usize)>,
    /// The uncertain parameters the verdict ranges over (name and range; empty: none):
    /// "certified" holds for every value in them, a counterexample names its values.
    #[serde(default)]
    pub parameter_ranges: Vec<(String, [f64; 2])>,
}

impl Certificate {
    /// "for every b in [4.5, 6], k in [1, 2]" (empty without uncertain parameters): what
    /// every verdict of the certificate ranges over.
    pub fn parameter_qualifier(&self) -> String {
        parameter_qualifier(&self.parameter_ranges)
    }
}

/// "for every b in [4.5, 6], k in [1, 2]" for these ranges (empty when there are none).
pub fn parameter_qualifier(ranges: &[(String, [f64; 2])]) -> String {
    if ranges.is_empty() {
        return String::new();
    }
    let each: Vec<String> = ranges
        .iter()
        .map(|(k, r)| format!("{k} in [{}, {}]", r[0], r[1]))
        .collect();
    format!("for every {}", each.join(", "))
}

/// Why a box was not certified (the first reason found, in this order).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Obstacle {
    /// f, g, u± or H may be undefined somewhere on the box (a division by 0, a logarithm
    /// or square root of a negative number, a real power of a negative base, a pole).
    Undefined,
    /// F⁺, F⁻ or H may jump on the box (sign, atan2 across its cut): Theorem 3 needs them C¹.
    Jump,
    /// H may not be C¹ where the box meets Σ (two branches of the automatic H may tie there,
    /// or the active one has a |·| kink).
    NonsmoothSwitching,
    /// ∇H may vanish where the box meets Σ (0 must be a regular value of H).
    SingularSwitching,
    /// The automatic μ2 H for n ≥ 3 is λmax of a symmetric matrix, differentiable where λmax
    /// is simple: no spectral gap was proved on a box that may meet Σ (a coarse box, or two
    /// eigenvalues meeting on Σ).
    EigenvalueGap,
    /// μ(g(u⁺ − u⁻)∇Hᵀ) = 0 on Σ could not be proved from the sign structure.
    Condition3,
    /// An upper bound of μ(∂F±/∂x) is above −c (a coarse box, or a true violation nearby).
    Margin,
}

impl Obstacle {
    /// Whether splitting the box cannot be expected to remove it (a structural cause at a
    /// point or surface inside the box, not a coarse bound).
    pub(super) fn structural(self) -> bool {
        matches!(
            self,
            Self::Undefined | Self::Jump | Self::NonsmoothSwitching | Self::SingularSwitching
        )
    }

    /// A sentence for the certificate's notes.
    pub fn describe(self) -> &'static str {
        match self {
            Self::Undefined => {
                "f, g, u± or H may be undefined there (division by 0, ln/sqrt of a negative number, a real power of a negative base, a pole)"
            }
            Self::Jump => {
                "F± or H may jump there (sign, atan2 across its cut): the theorem needs them C¹"
            }
            Self::NonsmoothSwitching => {
                "H may not be C¹ on Σ there (branches of μ tie, or a |·| kink of the active one)"
            }
            Self::SingularSwitching => "∇H may vanish on Σ there (0 must be a regular value of H)",
            Self::EigenvalueGap => {
                "H = λmax(S) + c̄ may not be C¹ on Σ there: no gap between the top two eigenvalues of the symmetric part was proved"
            }
            Self::Condition3 => {
                "μ(g(u⁺ − u⁻)∇Hᵀ) = 0 on Σ is not provable there from the sign structure"
            }
            Self::Margin => "the bound on μ(∂F±/∂x) there is above −c",
        }
    }
}

/// Certifies the conditions on the scenario's box C_d (× the uncertain parameters' box P)
/// within the options' budget.
pub fn certify(sys: &System, opts: &CertifyOptions) -> Result<Certificate, CertifyError> {
    let mut c = Certifier::new(sys, opts.clone())?;
    while !c.step(4096) {}
    Ok(c.finish())
}
