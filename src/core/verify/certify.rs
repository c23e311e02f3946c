//! Certified verification of Theorem 3's conditions on the whole box C_d by interval
//! branch-and-bound.
//!
//! The measures are built as expressions — μ1 and μ∞ as the max over columns/rows of
//! `a_jj + Σ|a_ij|` of W A W⁻¹, μ2 for n ≤ 2 by its closed form — and evaluated over boxes
//! with outward-rounded, decorated interval arithmetic ([`crate::core::expr::interval`]); μ2 for n ≥ 3
//! is enclosed from the interval symmetric part ([`super::enclosure::sym_lambda_max`]: the
//! midpoint's λmax proved by a congruence plus Weyl's bound, a Rayleigh quotient below). The
//! expressions come from [`super::measures`], the enclosures from [`super::enclosure`] and
//! the exact test of condition 3 from [`super::rank_one`]. The automatic μ2 H for n ≥ 3 is
//! λmax(S) + c̄ of the interval symmetric part, enclosed from both sides at every point of a
//! box by the same eigenvalue bounds; where a box may meet Σ it is C¹ only where λmax is
//! proved simple, with ∇H from the enclosed unit eigenvector ([`super::spectral`]). This
//! file judges boxes ([`Quantities`]) and runs the branch-and-bound ([`Certifier`]). A box is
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

use web_time::Instant;

use super::enclosure::{
    Enclosed, Enclosure, HEnclosure, MeasureForm, measure_form, narrow_to_level,
};
use super::measures::{CovectorMap, switching_form, weighted_covector, weighted_vector};
use super::rank_one::{rank_one_measure, rank_one_nonpositive};
use super::spectral::{simple_top_eigen, top_eigenvalue_gradient};
use std::ops::Range;

use crate::core::expr::interval::{Decoration, Interval};
use crate::core::expr::{Graph, NodeId};
use crate::core::model::measure::NormKind;
use crate::core::model::system::System;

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
}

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

/// Output ranges of the one enclosure that serves every box.
#[derive(Debug, Clone)]
struct Layout {
    /// H: its branches (one for a typed H), or the symmetric part whose λmax + c̄ it is.
    h: HEnclosure,
    /// Per H branch: ∇H_k (n), then W⁻ᵀ∇H_k (n) (none for the eigenvalue form, whose
    /// gradient is enclosed from its eigenvector).
    h_grad: Vec<std::ops::Range<usize>>,
    h_grad_weighted: Vec<std::ops::Range<usize>>,
    plus: MeasureForm,
    minus: MeasureForm,
    /// The jump g(u⁺ − u⁻) = d·a in the norm's coordinates: a (n) and, for one input, the
    /// scalar d = u⁺ − u⁻ (else d = 1).
    jump_dir: std::ops::Range<usize>,
    jump_scale: Option<usize>,
    /// Guards: F⁺ (n), then F⁻ (n).
    field_plus: std::ops::Range<usize>,
    field_minus: std::ops::Range<usize>,
}

/// The quantities a box is judged on, compiled once.
#[derive(Debug, Clone)]
pub struct Quantities {
    enc: Enclosure,
    layout: Layout,
    kind: NormKind,
    /// W⁻ᵀ for the eigenvalue form's gradient, enclosed numerically.
    covector: CovectorMap,
    n: usize,
    /// c = c̄ − δ.
    rate: f64,
    cond2_by_construction: bool,
    notes: Vec<String>,
}

/// The judgement of one box.
#[derive(Debug, Clone, Copy)]
pub(super) struct Judgement {
    /// Largest excess over a needed limit (≤ 0 when the box is certified; +∞ when a
    /// structural obstacle stands).
    pub(super) excess: f64,
    /// Condition 1 or 2 provably fails on the whole box: which, and the proved lower bound
    /// of μ over it.
    pub(super) fails_with: Option<(u8, f64)>,
    /// Why it is not certified.
    pub(super) obstacle: Option<Obstacle>,
}

/// How H is differentiated where a box may meet Σ.
#[derive(Debug, Clone, Copy)]
enum SigmaH {
    /// H = H_k there: every other branch is < 0 on the box.
    Branch(usize),
    /// H = λmax(S) + c̄ with λmax proved simple on the box.
    Eigenvalue,
}

/// The branch of H that is the only one that can reach 0 on the box, if there is one: then
/// H = H_k near Σ ∩ box (every other branch is < 0 on the box).
fn sole_branch_at_sigma(hb: &[Interval]) -> Option<usize> {
    let mut reaching = (0..hb.len()).filter(|&k| hb[k].hi >= 0.0);
    let k = reaching.next()?;
    reaching.next().is_none().then_some(k)
}

/// c = c̄ − δ, checked: δ finite and ≥ 0, c > 0.
fn certified_rate(sys: &System, delta: f64) -> Result<f64, CertifyError> {
    if !(delta.is_finite() && delta >= 0.0) {
        return Err(CertifyError::Delta(delta));
    }
    let rate = sys.c_bar - delta;
    if rate.is_nan() || rate <= 0.0 {
        return Err(CertifyError::Rate {
            c_bar: sys.c_bar,
            delta,
        });
    }
    Ok(rate)
}

/// Where H's outputs are: H's own, then per branch ∇H_k (n) and W⁻ᵀ∇H_k (n).
struct SwitchingRanges {
    h: HEnclosure,
    h_grad: Vec<Range<usize>>,
    h_grad_weighted: Vec<Range<usize>>,
}

/// Appends H's outputs, then per branch ∇H_k and W⁻ᵀ∇H_k; returns their output ranges.
fn switching_outputs(
    graph: &mut Graph,
    sys: &System,
    outputs: &mut Vec<NodeId>,
) -> SwitchingRanges {
    let n = sys.n;
    // Identical branches (hash-consed to one node) are one branch, not a tie.
    let h = HEnclosure::push(switching_form(graph, sys), n, outputs);
    let h_branches: Vec<NodeId> = match &h {
        HEnclosure::Branches(r) => outputs[r.clone()].to_vec(),
        HEnclosure::Eigenvalue { .. } => Vec::new(),
    };
    let mut h_grad = Vec::new();
    let mut h_grad_weighted = Vec::new();
    for &e in &h_branches {
        let grad: Vec<NodeId> = (0..n).map(|k| graph.diff(e, k as u32)).collect();
        h_grad.push(outputs.len()..outputs.len() + n);
        outputs.extend(&grad);
        let w = weighted_covector(graph, &sys.norm, &grad);
        h_grad_weighted.push(outputs.len()..outputs.len() + n);
        outputs.extend(w);
    }
    SwitchingRanges {
        h,
        h_grad,
        h_grad_weighted,
    }
}

/// Appends the jump g(u⁺ − u⁻) = d·a in the norm's coordinates: a (n outputs) and, for one
/// input, the scalar d = u⁺ − u⁻ so that its sign factors out (else d = 1, no output).
pub(super) fn jump_outputs(
    graph: &mut Graph,
    sys: &System,
    outputs: &mut Vec<NodeId>,
) -> (Range<usize>, Option<usize>) {
    let (n, sym) = (sys.n, sys.symbolic());
    let m = sym.u_plus.len();
    let (dir, scale): (Vec<NodeId>, Option<NodeId>) = if m == 1 {
        let col: Vec<NodeId> = (0..n).map(|r| sym.g[r][0]).collect();
        (col, Some(graph.sub(sym.u_plus[0], sym.u_minus[0])))
    } else {
        let jump = (0..n)
            .map(|r| {
                let mut acc = graph.constant(0.0);
                for k in 0..m {
                    let du = graph.sub(sym.u_plus[k], sym.u_minus[k]);
                    let t = graph.mul(sym.g[r][k], du);
                    acc = graph.add(acc, t);
                }
                acc
            })
            .collect();
        (jump, None)
    };
    let dir = weighted_vector(graph, &sys.norm, &dir);
    let jump_dir = outputs.len()..outputs.len() + n;
    outputs.extend(dir);
    let jump_scale = scale.map(|d| {
        outputs.push(d);
        outputs.len() - 1
    });
    (jump_dir, jump_scale)
}

/// What the certificate states without boxes: how μ2 is bounded, condition 2 by
/// construction, the weight's caveat, the rate and the constants' meaning.
fn setup_notes(
    sys: &System,
    delta: f64,
    plus: &MeasureForm,
    h: &HEnclosure,
    cond2_by_construction: bool,
) -> Vec<String> {
    let (n, norm) = (sys.n, &sys.norm);
    let mut notes = Vec::new();
    if matches!(h, HEnclosure::Eigenvalue { .. }) {
        notes.push(format!(
            "H = μ2(∂f/∂x) + c̄ for n = {n} is λmax(S) + c̄ of the symmetric part S (no closed form): its sign on a box rests on eigenvalue bounds valid at every point of the box (above: the midpoint's λmax proved by a congruence, plus Weyl's bound; below: a fixed vector's Rayleigh quotient over the interval matrix); where a box may meet Σ, H is taken as C¹ only where λmax is proved simple (the Rayleigh bound above a Courant–Fischer bound on λ2) and the entries of S are C¹, with ∇H = zᵀ(∂S/∂x_k)z for the unit eigenvector z enclosed by the residual over the gap (sin θ ≤ |r|/gap)"
        ));
    }
    if matches!(plus, MeasureForm::Symmetric(_)) {
        notes.push(format!(
            "μ2 for n = {n}: λmax of the midpoint matrix proved by a congruence, plus Weyl's bound for the radius (sound, tight on small boxes)"
        ));
    }
    if cond2_by_construction {
        notes.push(
            "condition 2 holds by construction: H = μ(∂f/∂x) + c̄ and ∂F⁻/∂x = ∂f/∂x, so μ(∂F⁻/∂x) = H − c̄ ≤ −c̄ on S̄⁻".into(),
        );
    }
    if norm.is_weighted() && norm.diagonal_weights().is_none() {
        notes.push(
            "the weight is not diagonal: the norm certified is |x| = |W x| for W as a double matrix (for a metric P, the double Cholesky factor); W⁻¹ is enclosed rigorously".into(),
        );
    }
    notes.push(format!(
        "rate c = c̄ − δ = {} on conditions 1 and 2; condition 3 is proved exactly (no slack)",
        sys.c_bar - delta
    ));
    notes.push(
        "constants are the f64 values the parser read; libm functions are widened by 4 ulps".into(),
    );
    notes
}

impl Quantities {
    /// Builds the measure expressions of F±, H and condition 3 for a system.
    pub fn new(sys: &System, delta: f64) -> Result<Self, CertifyError> {
        let rate = certified_rate(sys, delta)?;
        let n = sys.n;
        let sym = sys.symbolic();
        let mut graph = sym.graph.clone();
        let norm = &sys.norm;
        let mut outputs: Vec<NodeId> = Vec::new();
        let SwitchingRanges {
            h,
            h_grad,
            h_grad_weighted,
        } = switching_outputs(&mut graph, sys, &mut outputs);
        let plus = measure_form(&mut graph, norm, sym.jac_plus, n, &mut outputs);
        let minus = measure_form(&mut graph, norm, sym.jac_minus, n, &mut outputs);
        let (jump_dir, jump_scale) = jump_outputs(&mut graph, sys, &mut outputs);
        let cond2_by_construction = sym.switching.is_none() && sym.jac_minus == sym.jac_open;
        let notes = setup_notes(sys, delta, &plus, &h, cond2_by_construction);
        let no = outputs.len();
        let guards: Vec<NodeId> = sym
            .field_plus
            .iter()
            .chain(sym.field_minus)
            .copied()
            .collect();
        let enc = Enclosure::with_guards(&mut graph, &outputs, &guards, n);
        Ok(Self {
            enc,
            layout: Layout {
                h,
                h_grad,
                h_grad_weighted,
                plus,
                minus,
                jump_dir,
                jump_scale,
                field_plus: no..no + n,
                field_minus: no + n..no + 2 * n,
            },
            kind: norm.kind,
            covector: CovectorMap::new(norm, n),
            n,
            rate,
            cond2_by_construction,
            notes,
        })
    }

    /// Whether condition 2 is implied by the definition of S⁻.
    pub fn cond2_by_construction(&self) -> bool {
        self.cond2_by_construction
    }

    /// The jump's direction a and scale d (d = [1, 1] for several inputs).
    fn jump(&self, e: &Enclosed) -> (Vec<Interval>, Interval) {
        let a = e.values[self.layout.jump_dir.clone()].to_vec();
        let d = self
            .layout
            .jump_scale
            .map_or(Interval::point(1.0), |k| e.values[k]);
        (a, d)
    }

    pub(super) fn judge(
        &self,
        bx: &[Interval],
        e: &mut Enclosed,
        near_sigma: &mut Enclosed,
    ) -> Judgement {
        self.enc.enclose(bx, e);
        let l = &self.layout;
        let blocked = |o: Obstacle| Judgement {
            excess: f64::INFINITY,
            fails_with: None,
            obstacle: Some(o),
        };
        // H must be defined and continuous on every box: S̄± are read from its enclosure.
        match e.weakest(l.h.range()) {
            Decoration::Undefined => return blocked(Obstacle::Undefined),
            Decoration::Defined => return blocked(Obstacle::Jump),
            Decoration::Continuous => {}
        }
        let h = l.h.enclose(&e.values);
        let (meets_plus, meets_minus) = (h.hi >= 0.0, h.lo <= 0.0);
        // Where a side is met, its field must not jump and its Jacobian must be defined.
        for (meets, field, form) in [
            (meets_plus, &l.field_plus, &l.plus),
            (meets_minus, &l.field_minus, &l.minus),
        ] {
            if !meets {
                continue;
            }
            match e.weakest(field.clone()) {
                Decoration::Undefined => return blocked(Obstacle::Undefined),
                Decoration::Defined => return blocked(Obstacle::Jump),
                Decoration::Continuous => {}
            }
            if e.weakest(form.range()) == Decoration::Undefined {
                return blocked(Obstacle::Undefined);
            }
        }
        let limit = -self.rate;
        let mut excess = f64::NEG_INFINITY;
        let mut obstacle = None;
        let plus = l.plus.enclose(&e.values, self.n);
        let minus = l.minus.enclose(&e.values, self.n);
        if meets_plus {
            excess = excess.max(plus.hi - limit);
        }
        if meets_minus && !self.cond2_by_construction {
            excess = excess.max(minus.hi - limit);
        }
        if excess > 0.0 || excess.is_nan() {
            obstacle = Some(Obstacle::Margin);
        }
        let fails_with = if h.lo > 0.0 && plus.lo > limit {
            Some((1, plus.lo))
        } else if !self.cond2_by_construction && h.hi < 0.0 && minus.lo > limit {
            Some((2, minus.lo))
        } else {
            None
        };
        if meets_plus && meets_minus {
            match self.judge_at_sigma(bx, e, near_sigma) {
                Err(o) => return blocked(o),
                Ok(Some(cond3_excess)) => {
                    excess = excess.max(cond3_excess);
                    obstacle = obstacle.or(Some(Obstacle::Condition3));
                }
                Ok(None) => {}
            }
        }
        if excess.is_nan() {
            excess = f64::INFINITY;
        }
        Judgement {
            excess,
            fails_with,
            obstacle: if excess <= 0.0 { None } else { obstacle },
        }
    }

    /// Where the box may meet Σ: H must be C¹ there with ∇H ≠ 0 (else the obstacle), and
    /// condition 3 exact; Some(excess) when condition 3 is not proved.
    fn judge_at_sigma(
        &self,
        bx: &[Interval],
        e: &Enclosed,
        near_sigma: &mut Enclosed,
    ) -> Result<Option<f64>, Obstacle> {
        let (which, grad) = self.smooth_h(e)?;
        if !grad.iter().any(|g| g.excludes_zero()) {
            return Err(Obstacle::SingularSwitching);
        }
        // Condition 3 only matters on Σ ∩ box: judge it on the box narrowed to Σ by an
        // interval Newton step along an axis where ∂H/∂x_i ≠ 0 (none left: no Σ here).
        let Some(sb) = self.narrow_to_sigma(bx, which, &grad, near_sigma) else {
            return Ok(None);
        };
        self.enc.enclose(&sb, near_sigma);
        let ns = &*near_sigma;
        let b = match which {
            SigmaH::Branch(_) => self.weighted_gradient(which, ns, &grad),
            SigmaH::Eigenvalue => {
                // ∇H over the narrowed box from its own eigenvector where its gap is proved,
                // intersected with the whole box's (which holds on the part too).
                let narrowed = match self.smooth_h(ns) {
                    Ok((_, g)) => g
                        .iter()
                        .zip(&grad)
                        .map(|(p, q)| p.intersect(*q).unwrap_or(*q))
                        .collect(),
                    Err(_) => grad.clone(),
                };
                self.weighted_gradient(which, ns, &narrowed)
            }
        };
        let l = &self.layout;
        let (a, d) = self.jump(ns);
        let jump_range = l.jump_dir.start..l.jump_dir.end + usize::from(l.jump_scale.is_some());
        if ns.weakest(jump_range) == Decoration::Undefined {
            return Err(Obstacle::Undefined);
        }
        if rank_one_nonpositive(self.kind, &a, d, &b) {
            return Ok(None);
        }
        let ub = rank_one_measure(self.kind, &a, d, &b).hi;
        Ok(Some(if ub > 0.0 { ub } else { f64::MIN_POSITIVE }))
    }

    /// Which form of H is C¹ on the box `e` was last [`Enclosure::enclose`]d on, and ∇H
    /// over that box: the one branch of H that can reach 0 there (with a continuous
    /// gradient), or λmax + c̄ with λmax proved simple on the box and the entries of S C¹
    /// (then λmax is C¹ and ∇λmax = zᵀ(∂S/∂x_k)z for its unit eigenvector z, enclosed by
    /// [`simple_top_eigen`]). The obstacle otherwise.
    fn smooth_h(&self, e: &Enclosed) -> Result<(SigmaH, Vec<Interval>), Obstacle> {
        let l = &self.layout;
        match &l.h {
            HEnclosure::Branches(r) => {
                let k = sole_branch_at_sigma(&e.values[r.clone()])
                    .ok_or(Obstacle::NonsmoothSwitching)?;
                let grad = l.h_grad[k].clone();
                if e.weakest(grad.clone()) != Decoration::Continuous {
                    return Err(Obstacle::NonsmoothSwitching);
                }
                Ok((SigmaH::Branch(k), e.values[grad].to_vec()))
            }
            HEnclosure::Eigenvalue { upper, n, .. } => {
                if self.enc.gradient_decoration(e, upper.clone()) != Decoration::Continuous {
                    return Err(Obstacle::NonsmoothSwitching);
                }
                let top = simple_top_eigen(&e.values[upper.clone()], *n)
                    .ok_or(Obstacle::EigenvalueGap)?;
                let grad = top_eigenvalue_gradient(&top.vector, self.n, |p, k| {
                    self.enc.gradient(e, upper.start + p)[k]
                });
                Ok((SigmaH::Eigenvalue, grad))
            }
        }
    }

    /// W⁻ᵀ∇H (∇H in the norm's coordinates) over the box `e` was enclosed on, for the form
    /// `which`; `grad` is ∇H over that box (what the eigenvalue form is read from).
    fn weighted_gradient(&self, which: SigmaH, e: &Enclosed, grad: &[Interval]) -> Vec<Interval> {
        match which {
            SigmaH::Branch(k) => e.values[self.layout.h_grad_weighted[k].clone()].to_vec(),
            SigmaH::Eigenvalue => self.covector.apply(grad),
        }
    }

    /// H in the form `which` over the box `e` was enclosed on; None where it may be
    /// undefined.
    fn h_in_form(&self, which: SigmaH, e: &Enclosed) -> Option<Interval> {
        let l = &self.layout;
        let r = match which {
            SigmaH::Branch(k) => l.h.range().start + k..l.h.range().start + k + 1,
            SigmaH::Eigenvalue => l.h.range(),
        };
        if e.weakest(r.clone()) == Decoration::Undefined {
            return None;
        }
        Some(match which {
            SigmaH::Branch(_) => e.values[r.start],
            SigmaH::Eigenvalue => l.h.enclose(&e.values),
        })
    }

    /// A box holding Σ ∩ `bx`, where H (in the form `which`) is C¹ with gradient in `grad`
    /// and ∂H/∂x_i ≠ 0 for some i (checked by the caller): x_i is narrowed by interval
    /// Newton steps, x_i ∈ m − H(m, B)/∂_iH(B) (the mean-value theorem along x_i). None
    /// when the box provably misses Σ.
    fn narrow_to_sigma(
        &self,
        bx: &[Interval],
        which: SigmaH,
        grad: &[Interval],
        work: &mut Enclosed,
    ) -> Option<Vec<Interval>> {
        narrow_to_level(bx, grad, Interval::point(0.0), |at_m| {
            self.enc.enclose(at_m, work);
            self.h_in_form(which, work)
        })
    }

    /// A proved violation of condition 1 or 2 at the point `x`, if there is one: the point
    /// is inside S⁺ (or S⁻), F± and the measure's expressions are continuous there (so the
    /// violation holds on a neighbourhood where the Jacobian is the true one).
    fn violation_at(&self, x: &[f64], e: &mut Enclosed) -> Option<Counterexample> {
        self.enc.at_point(x, e);
        let l = &self.layout;
        if e.weakest(l.h.range()) != Decoration::Continuous {
            return None;
        }
        let h = l.h.enclose(&e.values);
        let limit = -self.rate;
        let sides = [
            (1u8, h.lo > 0.0, &l.field_plus, &l.plus),
            (
                2u8,
                h.hi < 0.0 && !self.cond2_by_construction,
                &l.field_minus,
                &l.minus,
            ),
        ];
        for (condition, inside, field, form) in sides {
            if !inside
                || e.weakest(field.clone()) != Decoration::Continuous
                || e.weakest(form.range()) != Decoration::Continuous
            {
                continue;
            }
            let mu = form.enclose(&e.values, self.n);
            if mu.lo > limit {
                return Some(Counterexample {
                    x: x.to_vec(),
                    condition,
                    mu_lower: mu.lo,
                    limit,
                    h_residual: None,
                });
            }
        }
        None
    }

    /// H at a point (the midpoint of its enclosure).
    fn h_at(&self, x: &[f64], e: &mut Enclosed) -> f64 {
        self.enc.at_point(x, e);
        self.layout.h.enclose(&e.values).mid()
    }

    /// A condition-3 violation on Σ inside the box: along each axis through the centre,
    /// where H changes sign, bisect to a bracket [a, b] of a few ulps; it is a proved
    /// counterexample when H is provably ≥ 0 at one end and ≤ 0 at the other and is C¹ on the
    /// bracket with one branch, and μ(g(u⁺ − u⁻)∇Hᵀ) > 0 on the whole bracket — so at
    /// the point of Σ inside it.
    fn sigma_violation(&self, bx: &[Interval], e: &mut Enclosed) -> Option<Counterexample> {
        let c: Vec<f64> = bx.iter().map(|i| i.mid()).collect();
        for i in 0..self.n {
            if bx[i].hi <= bx[i].lo {
                continue;
            }
            let (mut a, mut b) = (c.clone(), c.clone());
            a[i] = bx[i].lo;
            b[i] = bx[i].hi;
            let (mut ha, hb) = (self.h_at(&a, e), self.h_at(&b, e));
            if !(ha.is_finite() && hb.is_finite()) || (ha > 0.0) == (hb > 0.0) {
                continue;
            }
            let mut x = a.clone();
            for _ in 0..200 {
                x[i] = 0.5 * (a[i] + b[i]);
                if x[i] <= a[i] || x[i] >= b[i] {
                    break;
                }
                let hx = self.h_at(&x, e);
                if !hx.is_finite() {
                    break;
                }
                if (hx > 0.0) == (ha > 0.0) {
                    a[i] = x[i];
                    ha = hx;
                } else {
                    b[i] = x[i];
                }
            }
            // Near Σ, H's point enclosures straddle 0 (rounding): widen the bracket around
            // the located point until its ends have provably opposite signs.
            let (lo_end, hi_end) = (bx[i].lo, bx[i].hi);
            let centre = 0.5 * (a[i] + b[i]);
            let mut half = (b[i] - a[i])
                .abs()
                .max(f64::EPSILON * centre.abs().max(1e-300));
            for _ in 0..64 {
                let (mut pa, mut pb) = (a.clone(), b.clone());
                pa[i] = (centre - half).max(lo_end);
                pb[i] = (centre + half).min(hi_end);
                if let Some(cx) = self.proved_sigma_violation(&pa, &pb, i, e) {
                    return Some(cx);
                }
                if pa[i] <= lo_end && pb[i] >= hi_end {
                    break;
                }
                half *= 4.0;
            }
        }
        None
    }

    /// The proof of [`Self::sigma_violation`] on the bracket from `a` to `b` along axis `i`.
    fn proved_sigma_violation(
        &self,
        a: &[f64],
        b: &[f64],
        i: usize,
        e: &mut Enclosed,
    ) -> Option<Counterexample> {
        let l = &self.layout;
        self.enc.at_point(a, e);
        let ha = l.h.enclose(&e.values);
        self.enc.at_point(b, e);
        let hb = l.h.enclose(&e.values);
        // H ≥ 0 at one end and ≤ 0 at the other: Σ meets the closed bracket (H continuous).
        let opposite = (ha.lo >= 0.0 && hb.hi <= 0.0) || (ha.hi <= 0.0 && hb.lo >= 0.0);
        if !opposite {
            return None;
        }
        let bracket: Vec<Interval> = a
            .iter()
            .zip(b)
            .map(|(&p, &q)| Interval::new(p.min(q), p.max(q)))
            .collect();
        // The eigenvalue form's ∇H is read from the gradients; a branch's is an output.
        match l.h {
            HEnclosure::Eigenvalue { .. } => self.enc.enclose(&bracket, e),
            HEnclosure::Branches(_) => self.enc.over_box_plain(&bracket, e),
        }
        // The system itself must be defined and continuous there: a counterexample is a
        // point of a system the theorem is about.
        let fields = l.field_plus.start..l.field_minus.end;
        if e.weakest(l.h.range()) != Decoration::Continuous
            || e.weakest(fields) != Decoration::Continuous
        {
            return None;
        }
        // H C¹ on the bracket (one branch, or a simple top eigenvalue), ∇H enclosed.
        let (which, grad) = self.smooth_h(e).ok()?;
        let bw = self.weighted_gradient(which, e, &grad);
        let (av, d) = self.jump(e);
        let mu = rank_one_measure(self.kind, &av, d, &bw);
        let violated = if self.n == 1 {
            mu.excludes_zero()
        } else {
            mu.lo > 0.0
        };
        if !violated {
            return None;
        }
        let mut x = a.to_vec();
        x[i] = 0.5 * (a[i] + b[i]);
        let h_residual = (ha.mid().abs()).max(hb.mid().abs());
        Some(Counterexample {
            x,
            condition: 3,
            mu_lower: if self.n == 1 {
                mu.lo.abs().min(mu.hi.abs())
            } else {
                mu.lo
            },
            limit: 0.0,
            h_residual: Some(h_residual),
        })
    }
}

/// How far a child of a split is from settled: a child that is settled (certified, or
/// failing everywhere) scores best; otherwise its excess says how far it is from certified.
fn split_score(j: &Judgement) -> f64 {
    if j.excess <= 0.0 || j.fails_with.is_some() {
        f64::NEG_INFINITY
    } else {
        j.excess
    }
}

struct Pending {
    bx: Vec<Interval>,
    depth: u32,
    judgement: Option<Judgement>,
}

/// A resumable branch-and-bound: call [`Certifier::step`] until it says it is done (the
/// playground runs a slice per frame on the web), then [`Certifier::finish`].
pub struct Certifier {
    q: Quantities,
    opts: CertifyOptions,
    /// Breadth first, so a budget cut leaves coarse undecided boxes spread over C_d
    /// rather than one corner explored to the bottom.
    queue: std::collections::VecDeque<Pending>,
    leaves: Vec<LeafBox>,
    counterexample: Option<Counterexample>,
    evaluated: usize,
    certified_volume: f64,
    total_volume: f64,
    /// Axes with a non-degenerate range.
    axes: Vec<usize>,
    scale: Vec<f64>,
    work: Enclosed,
    near_sigma: Enclosed,
    /// Points a local search found where a condition seems to fail, to be proved first.
    candidates: Vec<Vec<f64>>,
    /// Why the undecided leaves are undecided, counted.
    obstacles: std::collections::BTreeMap<Obstacle, usize>,
    started: Instant,
    exhausted: bool,
}

impl Certifier {
    /// Sets up a run over the scenario's box C_d.
    pub fn new(sys: &System, opts: CertifyOptions) -> Result<Self, CertifyError> {
        let region = sys.scenario.region_box();
        Self::over_box(sys, &region, opts)
    }

    /// Sets up a run over a given box (one `[lo, hi]` per state).
    pub fn over_box(
        sys: &System,
        region: &[[f64; 2]],
        opts: CertifyOptions,
    ) -> Result<Self, CertifyError> {
        for (i, r) in region.iter().enumerate() {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] <= r[1]) {
                return Err(CertifyError::Unbounded {
                    state: sys.scenario.states[i].clone(),
                    lo: r[0],
                    hi: r[1],
                });
            }
        }
        let q = Quantities::new(sys, opts.delta)?;
        let candidates = search_violations(sys, region, q.rate, q.cond2_by_construction);
        let axes: Vec<usize> = (0..sys.n)
            .filter(|&i| region[i][1] > region[i][0])
            .collect();
        let scale: Vec<f64> = (0..sys.n)
            .map(|i| (region[i][1] - region[i][0]).max(f64::MIN_POSITIVE))
            .collect();
        let bx: Vec<Interval> = region.iter().map(|r| Interval::new(r[0], r[1])).collect();
        Ok(Self {
            q,
            opts,
            queue: std::collections::VecDeque::from([Pending {
                bx,
                depth: 0,
                judgement: None,
            }]),
            leaves: Vec::new(),
            counterexample: None,
            evaluated: 0,
            certified_volume: 0.0,
            total_volume: 1.0,
            axes,
            scale,
            work: Enclosed::default(),
            near_sigma: Enclosed::default(),
            candidates,
            obstacles: Default::default(),
            started: Instant::now(),
            exhausted: false,
        })
    }

    fn volume(&self, bx: &[Interval]) -> f64 {
        self.axes
            .iter()
            .map(|&i| (bx[i].hi - bx[i].lo) / self.scale[i])
            .product()
    }

    fn leaf(&mut self, p: &Pending, verdict: Verdict) {
        if verdict == Verdict::Certified {
            self.certified_volume += self.volume(&p.bx);
        }
        if verdict == Verdict::Undecided {
            let why = p
                .judgement
                .and_then(|j| j.obstacle)
                .unwrap_or(Obstacle::Margin);
            *self.obstacles.entry(why).or_default() += 1;
        }
        self.leaves.push(LeafBox {
            lo: p.bx.iter().map(|i| i.lo).collect(),
            hi: p.bx.iter().map(|i| i.hi).collect(),
            verdict,
            depth: p.depth,
        });
    }

    /// Processes up to `max_boxes` boxes; returns true when the run is over (nothing left,
    /// or the budget is spent).
    pub fn step(&mut self, max_boxes: usize) -> bool {
        if self.prove_candidates() {
            return true;
        }
        for _ in 0..max_boxes {
            if self.evaluated >= self.opts.max_boxes
                || self.started.elapsed().as_secs_f64() > self.opts.time_limit_secs
            {
                self.exhausted = !self.queue.is_empty();
                return true;
            }
            let Some(p) = self.queue.pop_front() else {
                return true;
            };
            if self.process(p) {
                return true;
            }
        }
        self.queue.is_empty()
    }

    /// The local search's points first: a failing law is refuted at once. True when that
    /// ends the run.
    fn prove_candidates(&mut self) -> bool {
        for x in std::mem::take(&mut self.candidates) {
            self.evaluated += 1;
            if self.counterexample.is_none()
                && let Some(cx) = self.q.violation_at(&x, &mut self.work)
            {
                self.counterexample = Some(cx);
                if self.opts.stop_at_counterexample {
                    return true;
                }
            }
        }
        false
    }

    /// Judges one box, then closes it as a leaf or queues its best split. True when a
    /// counterexample ends the run.
    fn process(&mut self, mut p: Pending) -> bool {
        let j = match p.judgement {
            Some(j) => j,
            None => {
                self.evaluated += 1;
                self.q.judge(&p.bx, &mut self.work, &mut self.near_sigma)
            }
        };
        p.judgement = Some(j);
        if j.excess <= 0.0 {
            self.leaf(&p, Verdict::Certified);
            return false;
        }
        let centre: Vec<f64> = p.bx.iter().map(|i| i.mid()).collect();
        let violation = self
            .q
            .violation_at(&centre, &mut self.work)
            .or_else(|| self.q.sigma_violation(&p.bx, &mut self.work));
        let violated = violation.is_some();
        // A violation of condition 3 lives on Σ (measure zero): no sub-box fails
        // everywhere, so like a structural obstacle it stops splitting at the floor.
        let on_sigma = violation.as_ref().is_some_and(|c| c.condition == 3);
        if let Some(cx) = violation
            && self.counterexample.is_none()
        {
            self.counterexample = Some(cx);
        }
        if violated && self.opts.stop_at_counterexample {
            self.leaf(&p, Verdict::Counterexample);
            // Whatever is left is not looked at: it counts as undecided.
            return true;
        }
        if let Some((condition, mu_lower)) = j.fails_with {
            return self.fails_everywhere(&p, centre, condition, mu_lower);
        }
        if self.at_floor(&p, &j, on_sigma) {
            let v = if violated {
                Verdict::Counterexample
            } else {
                Verdict::Undecided
            };
            self.leaf(&p, v);
            return false;
        }
        match self.best_split(&p) {
            Some((a, b)) => {
                self.queue.push_back(a);
                self.queue.push_back(b);
            }
            None => self.leaf(&p, Verdict::Undecided),
        }
        false
    }

    /// A box proved to fail on all of it (inside S⁺ or S⁻, F continuous, every matrix of the
    /// Jacobian's enclosure — Clarke's at kinks — above the limit): a counterexample even
    /// where no single point could be proved. True when that ends the run.
    fn fails_everywhere(
        &mut self,
        p: &Pending,
        centre: Vec<f64>,
        condition: u8,
        mu_lower: f64,
    ) -> bool {
        self.leaf(p, Verdict::Counterexample);
        if self.counterexample.is_some() {
            return false;
        }
        self.counterexample = Some(Counterexample {
            x: centre,
            condition,
            mu_lower,
            limit: -self.q.rate,
            h_residual: None,
        });
        self.opts.stop_at_counterexample
    }

    /// Whether a box is split no further: at the depth limit, with no axis to split, or
    /// small enough while blocked by a structural obstacle (2⁻¹⁰ of C_d per axis: a jump,
    /// an undefined point, a kink of H on Σ does not go away by splitting) or holding a
    /// proved violation on Σ (2⁻⁶ per axis: enough to draw where Σ fails).
    fn at_floor(&self, p: &Pending, j: &Judgement, on_sigma: bool) -> bool {
        let structural_floor = 10 * self.axes.len() as u32;
        let structural = j.obstacle.is_some_and(Obstacle::structural);
        let sigma_floor = 6 * self.axes.len() as u32;
        p.depth >= self.opts.max_depth
            || self.axes.is_empty()
            || (structural && p.depth >= structural_floor)
            || (on_sigma && p.depth >= sigma_floor)
    }

    /// Tries each axis and keeps the split whose worse half is best (None: no axis can be
    /// split in floats).
    fn best_split(&mut self, p: &Pending) -> Option<(Pending, Pending)> {
        let mut best: Option<((f64, f64, f64), Pending, Pending)> = None;
        for &i in &self.axes {
            let iv = p.bx[i];
            let mid = iv.mid();
            if !(mid > iv.lo && mid < iv.hi) {
                continue;
            }
            let mut a = p.bx.clone();
            let mut b = p.bx.clone();
            a[i] = Interval::new(iv.lo, mid);
            b[i] = Interval::new(mid, iv.hi);
            let ja = self.q.judge(&a, &mut self.work, &mut self.near_sigma);
            let jb = self.q.judge(&b, &mut self.work, &mut self.near_sigma);
            let (ea, eb) = (split_score(&ja), split_score(&jb));
            self.evaluated += 2;
            // Lexicographic: the lower worse half, then the lower better half (a split
            // that settles one side wins a tie), then the widest side.
            let rel = (iv.hi - iv.lo) / self.scale[i];
            let key = (ea.max(eb), ea.min(eb), -rel);
            let better = |k: &(f64, f64, f64)| {
                key.0
                    .total_cmp(&k.0)
                    .then(key.1.total_cmp(&k.1))
                    .then(key.2.total_cmp(&k.2))
                    .is_lt()
            };
            if best.as_ref().is_none_or(|(k, _, _)| better(k)) {
                let child = |bx, judgement| Pending {
                    bx,
                    depth: p.depth + 1,
                    judgement: Some(judgement),
                };
                best = Some((key, child(a, ja), child(b, jb)));
            }
        }
        best.map(|(_, a, b)| (a, b))
    }

    /// Processes boxes for about `secs` seconds of wall time (the playground's frame slice);
    /// returns true when the run is over.
    pub fn step_for(&mut self, secs: f64) -> bool {
        let t0 = Instant::now();
        loop {
            // 16 boxes between looks at the clock: a slice of a frame on the web stays short
            // even where a box costs a millisecond.
            if self.step(16) {
                return true;
            }
            if t0.elapsed().as_secs_f64() >= secs {
                return false;
            }
        }
    }

    /// Boxes evaluated so far.
    pub fn evaluated(&self) -> usize {
        self.evaluated
    }

    /// Leaves closed so far (for drawing progress).
    pub fn leaves(&self) -> &[LeafBox] {
        &self.leaves
    }

    /// The certificate; boxes still queued count as undecided.
    pub fn finish(mut self) -> Certificate {
        let pending = std::mem::take(&mut self.queue);
        let exhausted = self.exhausted || !pending.is_empty();
        for p in &pending {
            self.leaf(p, Verdict::Undecided);
        }
        let count = |v: Verdict| self.leaves.iter().filter(|b| b.verdict == v).count();
        let certified = count(Verdict::Certified);
        let undecided = count(Verdict::Undecided);
        let counterexample_boxes = count(Verdict::Counterexample);
        let verdict = if self.counterexample.is_some() || counterexample_boxes > 0 {
            Verdict::Counterexample
        } else if undecided == 0 {
            Verdict::Certified
        } else {
            Verdict::Undecided
        };
        Certificate {
            verdict,
            counterexample: self.counterexample.clone(),
            certified,
            undecided,
            counterexample_boxes,
            evaluated: self.evaluated,
            max_depth_reached: self.leaves.iter().map(|b| b.depth).max().unwrap_or(0),
            rate: self.q.rate,
            certified_fraction: self.certified_volume / self.total_volume,
            elapsed_secs: self.started.elapsed().as_secs_f64(),
            budget_exhausted: exhausted,
            notes: {
                let mut notes = self.q.notes.clone();
                for (o, k) in &self.obstacles {
                    notes.push(format!("{k} undecided box(es): {}", o.describe()));
                }
                notes
            },
            obstacles: self.obstacles.into_iter().collect(),
            boxes: self.leaves,
        }
    }
}

/// Where conditions 1 and 2 seem to fail: μ(∂F±/∂x) + c on a grid of ~4096 points of the
/// box, then a compass search (on the same side of Σ) from the six worst points, which finds
/// a maximum that lies between grid points. Returns the points where the excess is > 0,
/// worst first; the certifier proves them with intervals before it splits any box.
fn search_violations(
    sys: &System,
    region: &[[f64; 2]],
    rate: f64,
    cond2_by_construction: bool,
) -> Vec<Vec<f64>> {
    use crate::core::model::system::Loop;
    let n = sys.n;
    let sampled: Vec<usize> = (0..n).filter(|&i| region[i][1] > region[i][0]).collect();
    if sampled.is_empty() {
        return Vec::new();
    }
    let per = (4096f64.powf(1.0 / sampled.len() as f64).floor() as usize).max(2);
    let mut ev = sys.evaluator();
    let mut j = vec![0.0; n * n];
    // The excess on the side of x, and which side (+1 S⁺, −1 S⁻).
    let mut excess = |x: &[f64]| -> Option<(f64, i8)> {
        let h = ev.h_value(x);
        let (side, l) = if h > 0.0 {
            (1, Loop::Plus)
        } else if h < 0.0 && !cond2_by_construction {
            (-1, Loop::Minus)
        } else {
            return None;
        };
        ev.jacobian(l, x, &mut j);
        let v = sys.norm.mu(&j, n) + rate;
        v.is_finite().then_some((v, side))
    };
    let total = per.pow(sampled.len() as u32);
    let mut scored: Vec<(f64, i8, Vec<f64>)> = Vec::new();
    for idx in 0..total {
        let mut x: Vec<f64> = region.iter().map(|r| r[0]).collect();
        let mut rest = idx;
        for &i in &sampled {
            let k = rest % per;
            rest /= per;
            x[i] = region[i][0] + (region[i][1] - region[i][0]) * k as f64 / (per - 1) as f64;
        }
        if let Some((v, side)) = excess(&x) {
            scored.push((v, side, x));
        }
    }
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut found = Vec::new();
    for (mut best, side, mut x) in scored.into_iter().take(6) {
        let mut step: Vec<f64> = sampled
            .iter()
            .map(|&i| (region[i][1] - region[i][0]) / (per - 1) as f64)
            .collect();
        for _ in 0..400 {
            let mut improved = false;
            for (s, &i) in step.iter().zip(&sampled) {
                for dir in [1.0, -1.0] {
                    let mut y = x.clone();
                    y[i] = (x[i] + dir * s).clamp(region[i][0], region[i][1]);
                    if let Some((v, sd)) = excess(&y)
                        && sd == side
                        && v > best
                    {
                        (best, x, improved) = (v, y, true);
                    }
                }
            }
            if !improved {
                let mut small = true;
                for (s, &i) in step.iter_mut().zip(&sampled) {
                    *s *= 0.5;
                    small &= *s < 1e-13 * (region[i][1] - region[i][0]);
                }
                if small {
                    break;
                }
            }
        }
        if best > 0.0 {
            found.push((best, x));
        }
    }
    found.sort_by(|a, b| b.0.total_cmp(&a.0));
    found.into_iter().map(|(_, x)| x).collect()
}

/// Certifies the conditions on the scenario's box C_d within the options' budget.
pub fn certify(sys: &System, opts: &CertifyOptions) -> Result<Certificate, CertifyError> {
    let mut c = Certifier::new(sys, opts.clone())?;
    while !c.step(4096) {}
    Ok(c.finish())
}
