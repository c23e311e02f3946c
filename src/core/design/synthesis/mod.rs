//! Synthesis of u⁺ = Σ_k θ_k φ_k by linear programming (the paper's closing line: "a convex
//! optimization problem to compute numerically ... control gains").
//!
//! With F⁺ = f + g u⁺, the Jacobian ∂F⁺/∂x = ∂f/∂x + Σ_jk θ_jk ∂(g_{:,j} φ_k)/∂x is affine in
//! θ. For μ1 and μ∞ with a fixed weight W, μ(A) = max over columns (rows) of
//! `a_cc + Σ_{r≠c} |a_rc|` of W A W⁻¹, so μ(∂F⁺/∂x) ≤ −c̄ at a point is a set of linear
//! inequalities with one auxiliary variable per θ-dependent off-diagonal entry
//! (t ≥ ±a_rc). Condition 3 at a point of Σ, μ(g (u⁺ − u⁻) ∇Hᵀ) = 0, is μ(M(θ)) ≤ 0 for
//! n ≥ 2 (a rank-one matrix has μ ≥ 0 since μ ≥ max Re λ and one eigenvalue is 0) and the
//! equality M(θ) = 0 for n = 1. The objective is the control effort: the largest |u⁺| over
//! the sampled S̄⁺ ∩ C_d, or Σ|θ|.
//!
//! The LP is solved on a coarse grid of S̄⁺ ∩ C_d plus the Σ points on its edges, the law is
//! checked on a finer grid, violated points are added, and the LP is solved again; once the
//! grid holds, the interval certificate ([`crate::core::verify::certify`]) may add a proved
//! counterexample the same way. Condition 2 does not depend on u⁺: it is reported, not
//! designed. In the 2-norm condition 1 is a matrix inequality: a second-order cone for
//! n = 2, an LMI for n ≥ 3 ([`super::lmi`]); condition 3's rank-one jump is linear.
//!
//! Where it lives:
//! - `mod.rs` — the options, the result, the errors and [`synthesize`];
//! - `basis` — [`Basis`], the functions φ_k, parsed and expanded into terms;
//! - `rows` — a point's constraints as affine functions of θ (`Design`, `PointRows`);
//! - `lp` — where the LP is built and solved (μ1/μ∞);
//! - `two_norm` — the μ2/metric case: cones (n = 2), LMIs (n ≥ 3), the rank-one jump;
//! - `infeasible` — which constraint an infeasible program cannot meet, in words;
//! - `refine` — the solve–check–refine loop, the margin, the finished [`Synthesis`].

use crate::core::analysis::ConditionsReport;
use crate::core::design::effort::PeakEffort;
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;
use crate::core::verify::certify::{Certificate, CertifyOptions};

mod basis;
mod infeasible;
mod lp;
mod refine;
mod rows;
mod two_norm;

pub use basis::Basis;
use refine::Refinement;

/// What the synthesis minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// The largest |u⁺_j(x)| over the sampled S̄⁺ ∩ C_d.
    MaxAbs,
    /// Σ |θ|.
    SumAbs,
}

impl std::str::FromStr for Objective {
    type Err = String;

    /// "max-abs" (also "max", "peak") or "sum-abs" (also "l1", "sum").
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "max-abs" | "max" | "peak" => Ok(Self::MaxAbs),
            "sum-abs" | "l1" | "sum" => Ok(Self::SumAbs),
            other => Err(format!("`{other}`: use max-abs or sum-abs")),
        }
    }
}

impl Objective {
    /// "max-abs" or "sum-abs".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::MaxAbs => "max-abs",
            Self::SumAbs => "sum-abs",
        }
    }
}

/// Settings of a synthesis run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SynthesisOptions {
    /// The basis of u⁺.
    pub basis: Basis,
    /// The effort to minimise.
    pub objective: Objective,
    /// Points per sampled axis of the first LP.
    pub grid: usize,
    /// Points per sampled axis of the check after each solve.
    pub verify_grid: usize,
    /// Solve–check–add rounds at most.
    pub max_rounds: usize,
    /// |θ| ≤ this (keeps the LP bounded).
    pub coefficient_bound: f64,
    /// Design for μ(∂F⁺/∂x) ≤ −c̄ − margin on the LP's points (≥ 0; a margin makes the law
    /// hold between grid points too, at the price of effort).
    pub margin: f64,
    /// Run the interval certificate on the result (and refine on its counterexample).
    pub certify: Option<CertifyOptions>,
}

impl Default for SynthesisOptions {
    fn default() -> Self {
        Self {
            basis: Basis::Monomials(2),
            objective: Objective::MaxAbs,
            grid: 21,
            verify_grid: 201,
            max_rounds: 8,
            coefficient_bound: 1e6,
            margin: 0.0,
            certify: Some(refinement_certificate()),
        }
    }
}

/// Boxes the certificate of each candidate law may evaluate (about 4 s natively).
pub(crate) const REFINEMENT_BOXES: usize = 60_000;

/// The certificate a synthesis refines on: its budget is in boxes, not seconds, so that every
/// platform gets the same law (the browser's wasm is slower, and a certificate cut short
/// there finds no counterexample to refine on); the clock is only a guard.
pub fn refinement_certificate() -> CertifyOptions {
    CertifyOptions {
        max_boxes: REFINEMENT_BOXES,
        time_limit_secs: 120.0,
        ..Default::default()
    }
}

/// The most coefficients θ a synthesis takes (keeps the LP interactive).
pub(crate) const MAX_COEFFICIENTS: usize = 120;

/// Why no law came out.
#[derive(Debug, thiserror::Error)]
pub enum SynthesisError {
    /// The scenario does not compile.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A basis term does not parse.
    #[error("basis term `{term}`: {message}")]
    Basis {
        /// The term.
        term: String,
        /// The parse error.
        message: String,
    },
    /// Too many coefficients for an interactive LP.
    #[error(
        "the basis gives {0} coefficients (inputs × functions); at most {MAX_COEFFICIENTS} — use a lower degree or fewer functions"
    )]
    TooLarge(usize),
    /// No system input can act (g = 0 or no inputs).
    #[error("the system has no inputs (m = 0): there is no u⁺ to design")]
    NoInputs,
    /// The LP has no solution.
    #[error(
        "no u⁺ in the span of {basis} with {limits} satisfies conditions 1 and 3 on the grid (the LP is infeasible): {reason}{hint}"
    )]
    Infeasible {
        /// The basis tried.
        basis: String,
        /// What the program was bounded by: the coefficients' bound and condition 1's margin.
        limits: String,
        /// The constraint that cannot be met.
        reason: String,
        /// A suggestion.
        hint: String,
    },
    /// A negative or non-finite margin.
    #[error("the margin must be finite and ≥ 0, got {0}")]
    Margin(f64),
    /// The solver failed otherwise.
    #[error("the LP solver failed: {0}")]
    Solver(String),
}

/// The law found, with its checks (read back, e.g. from a web worker, without its
/// certificate: the playground certifies a law itself).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Synthesis {
    /// The law holds: the check grid says so and, when a certificate was asked for, it is
    /// certified on C_d.
    pub holds: bool,
    /// u⁺, one expression per input.
    pub u_plus: Vec<String>,
    /// The basis functions.
    pub basis: Vec<String>,
    /// `θ[j][k]`: coefficient of φ_k in input j.
    pub theta: Vec<Vec<f64>>,
    /// The objective minimised.
    pub objective: Objective,
    /// The effort of the law: for max-abs the proved upper bound of its peak |u⁺| over
    /// S̄⁺ ∩ C_d (`peak`), for sum-abs Σ|θ|.
    pub effort: f64,
    /// The peak |u⁺| enclosed from both sides (max-abs only).
    #[serde(default)]
    pub peak: Option<PeakEffort>,
    /// Solve rounds used.
    pub rounds: usize,
    /// Distinct constraint points in the last LP (S̄⁺ grid points and Σ points).
    pub constraint_points: usize,
    /// Σ points among them.
    pub sigma_points: usize,
    /// The three conditions of the result on the verification grid.
    pub check: ConditionsReport,
    /// The interval certificate of the result, when asked for.
    #[serde(skip_deserializing)]
    pub certificate: Option<Certificate>,
    /// Things the user should know (condition 2 failing, a round budget spent).
    pub warnings: Vec<String>,
}

/// The scenario with u⁺ replaced.
pub fn with_u_plus(sc: &Scenario, u_plus: &[String]) -> Scenario {
    let mut s = sc.clone();
    s.u_plus = Some(u_plus.to_vec());
    s
}

/// Designs u⁺ for the scenario: LP on a grid, refined on a finer grid and by the interval
/// certificate.
pub fn synthesize(sc: &Scenario, opts: &SynthesisOptions) -> Result<Synthesis, SynthesisError> {
    let sys = System::new(sc)?;
    let mut run = Refinement::new(sc, &sys, opts)?;
    loop {
        run.rounds += 1;
        if run.rows.is_empty() {
            // No point of S̄⁺ on the design grid: propose u⁺ = 0 and let the certificate judge.
            run.warnings
                .push("S̄⁺ ∩ C_d has no point on the design grid: u⁺ = 0 is proposed (the certificate decides whether it is enough)".into());
            run.theta = vec![0.0; run.design.p()];
            break;
        }
        let (th, eff) = run.solve()?;
        let (th, bad) = run.rounded(th);
        run.theta = th;
        run.effort = eff;
        let again = if bad.is_empty() {
            // The grid holds: certify, and refine on a proved counterexample.
            run.refine_on_certificate()?
        } else {
            run.refine_on_grid(&bad)
        };
        if !again {
            break;
        }
    }
    run.shrink_margin()?;
    run.finish()
}
