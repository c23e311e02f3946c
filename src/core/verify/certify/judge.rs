//! A box's judgement: the quantities compiled once for a system ([`Quantities`]: H, its
//! gradients, both measures, the jump, the guards) and how a box is judged on them
//! (conditions 1 and 2 on its sides of Σ, Σ's smoothness and condition 3 where it may meet Σ).

use std::ops::Range;

use super::Obstacle;

use crate::core::expr::interval::{Decoration, Interval};
use crate::core::expr::{Graph, NodeId};
use crate::core::model::measure::NormKind;
use crate::core::model::system::System;
use crate::core::verify::enclosure::{
    Enclosed, Enclosure, HEnclosure, MeasureForm, measure_form, narrow_to_level,
};
use crate::core::verify::error::CertifyError;
use crate::core::verify::measure_expressions::{
    CovectorMap, switching_form, weighted_covector, weighted_vector,
};
use crate::core::verify::rank_one::{rank_one_measure, rank_one_nonpositive};
use crate::core::verify::spectral::{simple_top_eigen, top_eigenvalue_gradient};

/// Output ranges of the one enclosure that serves every box.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    /// H: its branches (one for a typed H), or the symmetric part whose λmax + c̄ it is.
    pub(super) h: HEnclosure,
    /// Per H branch: ∇H_k (n), then W⁻ᵀ∇H_k (n) (none for the eigenvalue form, whose
    /// gradient is enclosed from its eigenvector).
    pub(super) h_grad: Vec<std::ops::Range<usize>>,
    pub(super) h_grad_weighted: Vec<std::ops::Range<usize>>,
    pub(super) plus: MeasureForm,
    pub(super) minus: MeasureForm,
    /// The jump g(u⁺ − u⁻) = d·a in the norm's coordinates: a (n) and, for one input, the
    /// scalar d = u⁺ − u⁻ (else d = 1).
    pub(super) jump_dir: std::ops::Range<usize>,
    pub(super) jump_scale: Option<usize>,
    /// Guards: F⁺ (n), then F⁻ (n).
    pub(super) field_plus: std::ops::Range<usize>,
    pub(super) field_minus: std::ops::Range<usize>,
}

/// The quantities a box is judged on, compiled once.
#[derive(Debug, Clone)]
pub(crate) struct Quantities {
    pub(super) enc: Enclosure,
    pub(super) layout: Layout,
    pub(super) kind: NormKind,
    /// W⁻ᵀ for the eigenvalue form's gradient, enclosed numerically.
    pub(super) covector: CovectorMap,
    pub(super) n: usize,
    /// c = c̄ − δ.
    pub(super) rate: f64,
    pub(super) cond2_by_construction: bool,
    pub(super) notes: Vec<String>,
}

/// The judgement of one box.
#[derive(Debug, Clone, Copy)]
pub(in crate::core::verify) struct Judgement {
    /// Largest excess over a needed limit (≤ 0 when the box is certified; +∞ when a
    /// structural obstacle stands).
    pub(in crate::core::verify) excess: f64,
    /// Condition 1 or 2 provably fails on the whole box: which, and the proved lower bound
    /// of μ over it.
    pub(in crate::core::verify) fails_with: Option<(u8, f64)>,
    /// Why it is not certified.
    pub(in crate::core::verify) obstacle: Option<Obstacle>,
}

/// How H is differentiated where a box may meet Σ.
#[derive(Debug, Clone, Copy)]
pub(super) enum SigmaH {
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
    let rate = sys.c_bar() - delta;
    if rate.is_nan() || rate <= 0.0 {
        return Err(CertifyError::Rate {
            c_bar: sys.c_bar(),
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
pub(in crate::core::verify) fn jump_outputs(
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
        sys.c_bar() - delta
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
        // Differentiated in the parameters too: the mean-value form then narrows over P.
        let enc = Enclosure::with_guards(&mut graph, &outputs, &guards, n + sys.n_params());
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

    /// Certifies the rate `rate` instead (H keeps its c̄): the sweep's rows of c̄.
    pub(crate) fn set_rate(&mut self, rate: f64) {
        self.rate = rate;
    }

    /// A point of C_d × P as (state, parameter values).
    pub(super) fn split_point(&self, mut y: Vec<f64>) -> (Vec<f64>, Vec<f64>) {
        let p = y.split_off(self.n.min(y.len()));
        (y, p)
    }

    /// The jump's direction a and scale d (d = [1, 1] for several inputs).
    pub(super) fn jump(&self, e: &Enclosed) -> (Vec<Interval>, Interval) {
        let a = e.values[self.layout.jump_dir.clone()].to_vec();
        let d = self
            .layout
            .jump_scale
            .map_or(Interval::point(1.0), |k| e.values[k]);
        (a, d)
    }

    pub(in crate::core::verify) fn judge(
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
    pub(super) fn smooth_h(&self, e: &Enclosed) -> Result<(SigmaH, Vec<Interval>), Obstacle> {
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
    pub(super) fn weighted_gradient(
        &self,
        which: SigmaH,
        e: &Enclosed,
        grad: &[Interval],
    ) -> Vec<Interval> {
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
}
