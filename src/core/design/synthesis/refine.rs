//! The solve–check–refine loop (`Refinement`): the design grid's rows, the check grid,
//! refinement on violated points and on the certificate's counterexamples, the margin's
//! raising and shrinking, the finished `Synthesis`.

use std::collections::HashSet;

use super::infeasible::explain_infeasible;
use super::lp::solve_lp;
use super::rows::{Design, PointRows, bits_key, sensitivity};
use super::two_norm::pinned_sigma_points;
use super::{Basis, Objective, Synthesis, SynthesisError, SynthesisOptions, with_u_plus};
use crate::core::analysis::{self, ConditionsReport, sample_regions};
use crate::core::design::effort::peak_effort;
use crate::core::expr::Scratch;
use crate::core::model::measure::NormKind;
use crate::core::model::scenario::Scenario;
use crate::core::model::system::System;
use crate::core::verify::certify::{self, Certificate, CertifyOptions};

/// How the margin warnings begin (one is kept: the last).
const MARGIN_SAID: &str = "the certificate cannot prove a law right at";

/// The first margin of a design meant to certify: 2% of max(|c̄|, 0.05).
fn margin_step(sys: &System) -> f64 {
    0.02 * sys.c_bar().abs().max(0.05)
}

/// θ rounded to `digits` significant decimal digits of the largest |θ| (a common quantum,
/// so solver noise on the small coefficients becomes 0).
fn round_significant(theta: &[f64], digits: i32) -> Vec<f64> {
    let scale = theta.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return theta.to_vec();
    }
    let e = scale.log10().floor() as i32;
    let q = 10f64.powi(digits - 1 - e);
    theta
        .iter()
        .map(|&v| {
            let r = (v * q).round() / q;
            // + 0.0 turns −0 into 0.
            if r.is_finite() { r + 0.0 } else { v }
        })
        .collect()
}

/// u⁺_j = Σ_k θ_jk φ_k as readable expressions.
fn law_text(sys: &System, basis: &[String], theta: &[f64], m: usize) -> Vec<String> {
    let k = basis.len();
    let sym = sys.symbolic();
    let mut g = sym.graph.clone();
    (0..m)
        .map(|j| {
            let mut acc = g.constant(0.0);
            // Highest terms first, so monomials read as polynomials usually do.
            for (q, term) in basis.iter().enumerate().rev() {
                let c = theta[j * k + q];
                if c == 0.0 {
                    continue;
                }
                let Ok(phi) = g.parse(term, sym.scope) else {
                    continue;
                };
                let t = if c == 1.0 {
                    phi
                } else if c == -1.0 {
                    g.neg(phi)
                } else {
                    let cc = g.constant(c);
                    g.mul(cc, phi)
                };
                acc = g.add(acc, t);
            }
            g.display(acc, &sys.scenario.states)
        })
        .collect()
}

/// The coefficients' bound a synthesis widens to when |θ| ≤ `coefficient_bound` is what
/// makes the program infeasible (the bound only keeps the program well scaled).
const WIDE_COEFFICIENT_BOUND: f64 = 1e12;

/// Boxes the peak effort's branch-and-bound may evaluate.
const PEAK_BOXES: usize = 20_000;

/// The state of the solve–check–refine loop: the LP's rows (each point once), the check
/// grid's rows (built once: θ only enters through their affine entries), the current θ.
pub(super) struct Refinement<'a> {
    pub(super) sc: &'a Scenario,
    pub(super) sys: &'a System,
    pub(super) opts: &'a SynthesisOptions,
    /// The options the programs are solved with: the coefficients' bound may be widened.
    pub(super) lp: SynthesisOptions,
    /// The smallest margin found infeasible: no margin at or above it is tried again.
    pub(super) margin_cap: f64,
    pub(super) design: Design<'a>,
    pub(super) scratch: Scratch,
    pub(super) buf: Vec<f64>,
    pub(super) rows: Vec<PointRows>,
    pub(super) seen: HashSet<Vec<u64>>,
    pub(super) fine_rows: Vec<PointRows>,
    /// The check's tolerance on a constraint's excess.
    pub(super) tol: f64,
    pub(super) theta: Vec<f64>,
    pub(super) effort: f64,
    pub(super) rounds: usize,
    pub(super) certificate: Option<Certificate>,
    pub(super) warnings: Vec<String>,
}

impl<'a> Refinement<'a> {
    /// The design, the first LP's rows and the check grid's rows.
    pub(super) fn new(
        sc: &'a Scenario,
        sys: &'a System,
        opts: &'a SynthesisOptions,
    ) -> Result<Self, SynthesisError> {
        let mut design = Design::new(sys, opts)?;
        // μ2 for n ≥ 3 is proved by an enclosure that is never tight at equality: a law
        // meant to be certified starts with the first margin step (see `raise_margin`).
        let preset = opts.certify.is_some()
            && opts.margin == 0.0
            && sys.norm.kind == NormKind::Two
            && sys.n >= 3;
        if preset {
            design.margin = margin_step(sys);
        }
        let mut run = Self {
            sc,
            sys,
            opts,
            lp: opts.clone(),
            margin_cap: f64::INFINITY,
            scratch: design.program.scratch(),
            buf: vec![0.0; design.program.n_outputs()],
            theta: vec![0.0; design.p()],
            design,
            rows: Vec::new(),
            seen: HashSet::new(),
            fine_rows: Vec::new(),
            tol: 1e-9 * sys.c_bar().abs().max(1.0),
            effort: 0.0,
            rounds: 0,
            certificate: None,
            warnings: Vec::new(),
        };
        // The first LP stays small (the simplex is the cost): at most ~300 grid points, 17²
        // in 2-D, 6³ in 3-D; refinement adds what the check grid finds, 256 points a round.
        // With uncertain parameters every point's rows are taken at P's corners and centre
        // (H, hence the sets, is the nominal one); the certificate's counterexamples in
        // (x, p) refine further.
        let p_box: Vec<[f64; 2]> = sys.uncertain_params().iter().map(|(_, _, r)| *r).collect();
        let p_samples = crate::core::verify::sweep::parameter_samples(&p_box);
        let coarse = sample_regions(sys, opts.grid, 300.0);
        for p in &p_samples {
            for x in &coarse.plus {
                let r = run.rows_at_params(x, p, None);
                run.push_rows(r);
            }
            for (x, grad) in &coarse.sigma {
                let r = run.rows_at_params(x, p, Some(grad));
                run.push_rows(r);
            }
        }
        let fine = sample_regions(sys, opts.verify_grid, 6.0e4);
        let mut fine_rows = Vec::with_capacity(fine.plus.len() + fine.sigma.len());
        for p in &p_samples {
            for x in &fine.plus {
                fine_rows.push(run.rows_at_params(x, p, None));
            }
            for (x, g) in &fine.sigma {
                fine_rows.push(run.rows_at_params(x, p, Some(g)));
            }
        }
        run.fine_rows = fine_rows;
        if preset {
            run.warnings.push(format!(
                "{MARGIN_SAID} μ(∂F⁺/∂x) = −c̄ (μ2, n ≥ 3): designed with a margin of {} instead",
                run.design.margin
            ));
        }
        Ok(run)
    }

    /// A point's rows (with ∇H at a point of Σ), at the uncertain parameters' values `p`.
    pub(super) fn rows_at_params(
        &mut self,
        x: &[f64],
        p: &[f64],
        grad: Option<&[f64]>,
    ) -> PointRows {
        self.design.program.set_params(&mut self.scratch, p);
        self.design
            .rows_at(x, &mut self.scratch, &mut self.buf, grad)
    }

    /// Adds a point's rows to the LP unless the point is there already.
    fn push_rows(&mut self, r: PointRows) -> bool {
        if self.seen.insert(bits_key(&r)) {
            self.rows.push(r);
            true
        } else {
            false
        }
    }

    /// Solves the program on the LP's rows. Where it is infeasible, what the tool added is
    /// relaxed before "no law" is said: the coefficients' bound is widened to
    /// [`WIDE_COEFFICIENT_BOUND`], then a design margin the user did not ask for is dropped
    /// (condition 1 at −c̄ itself); each relaxation is stated in the warnings, and the error
    /// names the limits that were left.
    pub(super) fn solve(&mut self) -> Result<(Vec<f64>, f64), SynthesisError> {
        loop {
            match solve_lp(&self.design, &self.rows, &self.lp) {
                Err(SynthesisError::Infeasible { .. })
                    if self.lp.coefficient_bound < WIDE_COEFFICIENT_BOUND =>
                {
                    self.warnings.push(format!(
                        "no law with |θ_k| ≤ {}: the bound was widened to {WIDE_COEFFICIENT_BOUND}",
                        self.lp.coefficient_bound
                    ));
                    self.lp.coefficient_bound = WIDE_COEFFICIENT_BOUND;
                }
                Err(SynthesisError::Infeasible { .. })
                    if self.design.margin > 0.0 && self.opts.margin == 0.0 =>
                {
                    let old = self.design.margin;
                    self.margin_cap = self.margin_cap.min(old);
                    self.set_margin(0.0);
                    self.warnings.retain(|w| !w.starts_with(MARGIN_SAID));
                    self.warnings.push(format!(
                        "{MARGIN_SAID} a margin of {old}: condition 1 with it is infeasible, so the law is designed for μ(∂F⁺/∂x) ≤ −c̄ itself (the certificate may then be undecided where it binds)"
                    ));
                }
                Err(e) => return Err(self.explained(e)),
                Ok(v) => return Ok(v),
            }
        }
    }

    /// Moves every row's condition-1 limit to −c̄ − `new`.
    fn set_margin(&mut self, new: f64) {
        let old = self.design.margin;
        self.design.margin = new;
        for r in self.rows.iter_mut().chain(self.fine_rows.iter_mut()) {
            // Condition 1 is the constraint with the check's slack (condition 3 has none).
            for c in r.constraints.iter_mut().filter(|c| c.slack > 0.0) {
                c.limit -= new - old;
            }
        }
        self.seen = self.rows.iter().map(bits_key).collect();
    }

    /// The limits an infeasible program was solved under, for its message.
    pub(super) fn limits(&self) -> String {
        let margin = if self.design.margin > 0.0 {
            format!(
                "condition 1 at −c̄ − {} (a design margin)",
                self.design.margin
            )
        } else {
            "condition 1 at −c̄ (no margin)".into()
        };
        format!("|θ_k| ≤ {} and {margin}", self.lp.coefficient_bound)
    }

    /// An infeasible LP explained: which condition cannot be met where, and what to try.
    fn explained(&self, e: SynthesisError) -> SynthesisError {
        let opts = &self.lp;
        match e {
            SynthesisError::Infeasible { .. } => SynthesisError::Infeasible {
                basis: opts.basis.to_string(),
                limits: self.limits(),
                reason: explain_infeasible(&self.design, &self.rows, opts),
                hint: if matches!(opts.basis, Basis::Monomials(d) if d < 3) {
                    "; try a richer basis, e.g. monomials:3, or a smaller C_d".into()
                } else {
                    "; try another basis or a smaller C_d".into()
                },
            },
            other => other,
        }
    }

    /// How far θ = t is from violating the point's constraints: the largest excess over
    /// its tolerance (> 0: violated; NaN where μ is undefined, never a violation). Also the
    /// excess itself.
    fn row_slack(&self, r: &PointRows, t: &[f64]) -> (f64, f64) {
        r.constraints
            .iter()
            .map(|c| {
                let excess = if c.equality {
                    c.a.iter().map(|l| l.value(t).abs()).fold(0.0, f64::max)
                } else {
                    self.design.mu_of(&c.a, t) - c.limit
                };
                // Condition 3 (no slack: the certificate proves it exactly) is judged a
                // thousand times tighter than condition 1: only the Σ points' own
                // bisection error (~1e-16 relative) is forgiven.
                let tolerance = if c.slack == 0.0 && !c.equality {
                    1e-3 * self.tol
                } else {
                    self.tol
                };
                (excess - tolerance, excess)
            })
            .fold(
                (f64::NEG_INFINITY, f64::NEG_INFINITY),
                |(s, e), (s2, e2)| {
                    if s2 > s { (s2, e2) } else { (s, e) }
                },
            )
    }

    /// The points of `set` where θ = t violates a constraint by more than the tolerance, as
    /// (excess, index), worst first.
    fn violations(&self, set: &[PointRows], t: &[f64]) -> Vec<(f64, usize)> {
        self.violations_among(set, t, 0..set.len())
    }

    /// [`Self::violations`] over the given indices of `set` only.
    fn violations_among(
        &self,
        set: &[PointRows],
        t: &[f64],
        among: impl Iterator<Item = usize>,
    ) -> Vec<(f64, usize)> {
        let mut v: Vec<(f64, usize)> = among
            .filter_map(|i| {
                let (slack, excess) = self.row_slack(&set[i], t);
                (slack > 0.0).then_some((excess, i))
            })
            .collect();
        v.sort_by(|a, b| b.0.total_cmp(&a.0));
        v
    }

    /// The effort of a θ on the LP's own points, to compare roundings with the optimum.
    fn effort_of(&self, t: &[f64]) -> f64 {
        match self.opts.objective {
            Objective::SumAbs => t.iter().map(|v| v.abs()).sum(),
            Objective::MaxAbs => self
                .rows
                .iter()
                .filter(|r| !r.sigma)
                .flat_map(|r| r.inputs.iter().map(|l| l.value(t).abs()))
                .fold(0.0, f64::max),
        }
    }

    /// The shortest decimal rounding of the LP's θ that still passes the check grid at
    /// (nearly) the optimal effort, or θ itself; with the check grid's violations.
    pub(super) fn rounded(&self, th: Vec<f64>) -> (Vec<f64>, Vec<(f64, usize)>) {
        let optimum = self.effort_of(&th);
        // A rounding moves each entry of a point's matrices by at most ‖Δθ‖∞ Σ|c|, and μ
        // (any of the three) by at most the sum of the entries' moves: points that far
        // from violating at θ need no second look.
        let fine_slack: Vec<f64> = self
            .fine_rows
            .iter()
            .map(|r| self.row_slack(r, &th).0)
            .collect();
        let gain: Vec<f64> = self.fine_rows.iter().map(sensitivity).collect();
        (1..=15)
            .map(|d| round_significant(&th, d))
            .find_map(|t| {
                if self.effort_of(&t) > optimum * (1.0 + 1e-6) + 1e-12 {
                    return None;
                }
                // Not worse than the LP on its own points (certificate points among them).
                if !self.violations(&self.rows, &t).is_empty() {
                    return None;
                }
                let dt = t
                    .iter()
                    .zip(&th)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let near = (0..self.fine_rows.len()).filter(|&i| {
                    let bound = fine_slack[i] + dt * gain[i];
                    bound > 0.0 || bound.is_nan()
                });
                let b = self.violations_among(&self.fine_rows, &t, near);
                b.is_empty().then_some((t, b))
            })
            .unwrap_or_else(|| {
                let b = self.violations(&self.fine_rows, &th);
                (th.iter().map(|v| v + 0.0).collect(), b)
            })
    }

    /// The check grid's violated points join the LP (up to 256, worst first); false when
    /// the rounds are spent or nothing new could be added.
    pub(super) fn refine_on_grid(&mut self, bad: &[(f64, usize)]) -> bool {
        if self.rounds >= self.opts.max_rounds {
            self.warnings.push(format!(
                "{} check-grid points still violate the conditions after {} rounds",
                bad.len(),
                self.rounds
            ));
            return false;
        }
        let mut added = 0;
        // The check grid's rows are already built: they join the LP as they are.
        for &(_, i) in bad.iter().take(256) {
            if self.push_rows(self.fine_rows[i].clone()) {
                added += 1;
            }
        }
        if added == 0 {
            self.warnings.push(
                "the check grid's violations are already in the LP (solver tolerance)".into(),
            );
            return false;
        }
        true
    }

    /// Certifies the current law; a proved counterexample of condition 1 or 3 joins the
    /// LP (true: solve again). False when there is nothing to refine on.
    pub(super) fn refine_on_certificate(&mut self) -> Result<bool, SynthesisError> {
        let Some(copts) = &self.opts.certify else {
            return Ok(false);
        };
        let text = law_text(self.sys, &self.design.basis, &self.theta, self.design.m);
        let cand = System::new(&with_u_plus(self.sc, &text))?;
        let cert = match certify::certify(&cand, copts) {
            Ok(cert) => cert,
            Err(e) => {
                self.warnings.push(format!("not certified: {e}"));
                return Ok(false);
            }
        };
        let cx = cert.counterexample.clone();
        let tight = cert.verdict == certify::Verdict::Undecided
            && cert
                .obstacles
                .iter()
                .any(|(o, _)| *o == certify::Obstacle::Margin);
        self.certificate = Some(cert);
        if tight && cx.is_none() && self.rounds < self.opts.max_rounds && self.raise_margin() {
            self.certificate = None;
            return Ok(true);
        }
        let Some(cx) = cx.filter(|cx| cx.condition != 2 && self.rounds < self.opts.max_rounds)
        else {
            return Ok(false);
        };
        // A jump right at 0 along Σ: aim further inside from now on.
        let deeper = cx.condition == 3 && self.design.sigma_inset < 1e-1;
        if deeper {
            self.design.sigma_inset *= 10.0;
        }
        // Condition 1: the point joins S̄⁺'s rows; condition 3: Σ's, with ∇H there (H does
        // not depend on u⁺).
        let grad = (cx.condition == 3).then(|| {
            let mut g = vec![0.0; self.sys.n];
            self.sys.evaluator().grad_h(&cx.x, &mut g);
            g
        });
        let r = self.rows_at_params(&cx.x, &cx.params, grad.as_deref());
        if !self.push_rows(r) && !deeper {
            return Ok(false);
        }
        self.certificate = None;
        Ok(true)
    }

    /// The least-effort law meets condition 1 with equality at its binding points, where
    /// no enclosure can prove it: design for μ(∂F⁺/∂x) ≤ −c̄ − margin instead, the margin
    /// 2% of max(|c̄|, 0.05) at first and doubled each time, up to 16% (false: at the cap).
    /// Every row's condition-1 limit moves with it.
    pub(super) fn raise_margin(&mut self) -> bool {
        let step = margin_step(self.sys);
        let old = self.design.margin;
        let mut new = if old < step { step } else { 2.0 * old };
        // Below a margin found infeasible: halfway to it, while that still moves.
        if new >= self.margin_cap {
            new = 0.5 * (old + self.margin_cap);
        }
        if new > 8.0 * step + 1e-12 || new - old < step / 8.0 {
            return false;
        }
        self.set_margin(new);
        self.warnings.retain(|w| !w.starts_with(MARGIN_SAID));
        self.warnings.push(format!(
            "{MARGIN_SAID} μ(∂F⁺/∂x) = −c̄ where it binds: designed with a margin of {new} instead"
        ));
        true
    }

    /// A certified law designed with a margin m the user did not ask for: the law for m/4 is
    /// tried, then (if the certificate does not prove it) the one for m/2, and the smallest
    /// margin whose law is certified (with headroom in the certificate's budget) is kept, so
    /// that the law costs little more effort than the certificate needs; the warning states
    /// the margin kept.
    pub(super) fn shrink_margin(&mut self) -> Result<(), SynthesisError> {
        let certified = self
            .certificate
            .as_ref()
            .is_some_and(|c| c.verdict == certify::Verdict::Certified);
        let Some(copts) = self.opts.certify.clone() else {
            return Ok(());
        };
        if self.opts.margin > 0.0 || self.design.margin == 0.0 || !certified {
            return Ok(());
        }
        // With headroom: proved within 8 bisections and half the boxes less than the
        // refinement's budget, so that every certificate the playground runs (depth 40)
        // proves the law kept too.
        let copts = CertifyOptions {
            max_depth: copts.max_depth.saturating_sub(8),
            max_boxes: copts.max_boxes / 2,
            ..copts
        };
        let start = self.design.margin;
        for fraction in [0.25, 0.5] {
            let (margin, theta, effort) = (self.design.margin, self.theta.clone(), self.effort);
            self.set_margin(start * fraction);
            let candidate = solve_lp(&self.design, &self.rows, &self.lp)
                .ok()
                .map(|(th, eff)| (self.rounded(th), eff))
                .filter(|((_, bad), _)| bad.is_empty())
                .map(|((th, _), eff)| (th, eff));
            let cert = match &candidate {
                Some((th, _)) => {
                    let text = law_text(self.sys, &self.design.basis, th, self.design.m);
                    let cand = System::new(&with_u_plus(self.sc, &text))?;
                    certify::certify(&cand, &copts).ok()
                }
                None => None,
            };
            match (candidate, cert) {
                (Some((th, eff)), Some(c)) if c.verdict == certify::Verdict::Certified => {
                    self.theta = th;
                    self.effort = eff;
                    self.certificate = Some(c);
                    break;
                }
                _ => {
                    self.set_margin(margin);
                    self.theta = theta;
                    self.effort = effort;
                }
            }
        }
        if self.design.margin < start {
            self.warnings.retain(|w| !w.starts_with(MARGIN_SAID));
            self.warnings.push(format!(
                "{MARGIN_SAID} μ(∂F⁺/∂x) = −c̄ where it binds: designed with a margin of {}, the smaller of {start}/4 and {start}/2 whose law the certificate proves",
                self.design.margin
            ));
        }
        Ok(())
    }

    /// The final law checked on the check grid's budget and certified (unless the last
    /// round's certificate stands).
    pub(super) fn finish(mut self) -> Result<Synthesis, SynthesisError> {
        let m = self.design.m;
        let u_plus = law_text(self.sys, &self.design.basis, &self.theta, m);
        let final_sys = System::new(&with_u_plus(self.sc, &u_plus))?;
        let check = self.final_check(&final_sys);
        let pinned = pinned_sigma_points(&self.design, &self.rows);
        if pinned > 0 && !check.holds {
            self.warnings.push(format!(
                "at {pinned} Σ point(s) ∇H is not along g, so condition 3 asks u⁺ = u⁻ there (μ2 of a rank-one a bᵀ is 0 only for a = −t b): type an H whose gradient is along g on Σ"
            ));
        }
        // Certified even where the LP's grid met no point of S̄⁺: a grid can miss a small S⁺.
        if self.certificate.is_none()
            && let Some(copts) = &self.opts.certify
            && let Ok(cert) = certify::certify(&final_sys, copts)
        {
            self.certificate = Some(cert);
        }
        let certificate = self.certificate;
        // A certificate asked for and not given (the certifier refused the system) is not a
        // certified law.
        let asked = self.opts.certify.is_some();
        let holds = check.holds
            && match &certificate {
                Some(c) => c.verdict == certify::Verdict::Certified,
                None => !asked,
            };
        if check.holds && !holds {
            self.warnings.push(format!(
                "the law holds on the check grid but the certificate says {}: it is not reported as holding",
                certificate.as_ref().map_or("nothing", |c| c.verdict.as_str())
            ));
        }
        let k = self.design.k;
        let peak =
            (self.opts.objective == Objective::MaxAbs).then(|| peak_effort(&final_sys, PEAK_BOXES));
        let effort = match (&peak, self.opts.objective) {
            (Some(p), _) => p.upper,
            (None, Objective::SumAbs) => self.theta.iter().map(|v| v.abs()).sum(),
            (None, Objective::MaxAbs) => 0.0,
        };
        Ok(Synthesis {
            holds,
            u_plus,
            basis: self.design.basis.clone(),
            theta: (0..m)
                .map(|j| self.theta[j * k..(j + 1) * k].to_vec())
                .collect(),
            objective: self.opts.objective,
            effort,
            peak,
            rounds: self.rounds,
            constraint_points: self.rows.len(),
            sigma_points: self.rows.iter().filter(|r| r.sigma).count(),
            check,
            certificate,
            warnings: self.warnings,
        })
    }

    /// The conditions of the final law on a grid with the check grid's budget
    /// (check_conditions alone would go to 4e6 points); warns where condition 2 fails.
    fn final_check(&mut self, final_sys: &System) -> ConditionsReport {
        let opts = self.opts;
        let d = final_sys
            .scenario
            .region_box()
            .iter()
            .filter(|r| r[1] > r[0])
            .count()
            .max(1);
        let per = opts
            .verify_grid
            .min(6.0e4f64.powf(1.0 / d as f64).floor() as usize)
            .max(2);
        if per < opts.verify_grid {
            self.warnings.push(format!(
                "the check grid was capped at {per} points per axis (at most 6e4 points in {d}-D), not the {} asked for",
                opts.verify_grid
            ));
        }
        let check = analysis::check_conditions(final_sys, per);
        if let Some(c2) = check.conditions.get(1)
            && !c2.holds
        {
            self.warnings.push(format!(
                "condition 2 fails (worst μ(∂F⁻/∂x) = {:.4} at {:?}{}): u⁺ cannot fix S̄⁻; change u⁻, c̄ or C_d",
                c2.worst.unwrap_or(f64::NAN),
                c2.at.clone().unwrap_or_default(),
                c2.worst_params
                    .as_ref()
                    .map_or(String::new(), |p| format!(" with the parameters {p:?}"))
            ));
        }
        check
    }
}
