//! Counterexamples: where a condition seems to fail (a grid and a compass search over the
//! box) and the interval proof that it does fail there (at a point, or across Σ on a
//! bracket of a few ulps).

use super::Counterexample;
use super::judge::Quantities;

use crate::core::expr::interval::{Decoration, Interval};
use crate::core::model::system::System;
use crate::core::verify::enclosure::{Enclosed, HEnclosure};
use crate::core::verify::rank_one::rank_one_measure;

impl Quantities {
    /// A proved violation of condition 1 or 2 at the point `x`, if there is one: the point
    /// is inside S⁺ (or S⁻), F± and the measure's expressions are continuous there (so the
    /// violation holds on a neighbourhood where the Jacobian is the true one).
    pub(super) fn violation_at(&self, x: &[f64], e: &mut Enclosed) -> Option<Counterexample> {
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
                let (x, params) = self.split_point(x.to_vec());
                return Some(Counterexample {
                    x,
                    params,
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
    pub(super) fn h_at(&self, x: &[f64], e: &mut Enclosed) -> f64 {
        self.enc.at_point(x, e);
        self.layout.h.enclose(&e.values).mid()
    }

    /// A condition-3 violation on Σ inside the box: along each axis through the centre,
    /// where H changes sign, bisect to a bracket [a, b] of a few ulps; it is a proved
    /// counterexample when H is provably ≥ 0 at one end and ≤ 0 at the other and is C¹ on the
    /// bracket with one branch, and μ(g(u⁺ − u⁻)∇Hᵀ) > 0 on the whole bracket — so at
    /// the point of Σ inside it.
    pub(super) fn sigma_violation(
        &self,
        bx: &[Interval],
        e: &mut Enclosed,
    ) -> Option<Counterexample> {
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
        let (x, params) = self.split_point(x);
        Some(Counterexample {
            x,
            params,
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

/// Where conditions 1 and 2 seem to fail: μ(∂F±/∂x) + c on a grid of ~4096 points of the
/// box (states, then uncertain parameters), then a compass search (on the same side of Σ) from the six worst points, which finds
/// a maximum that lies between grid points. Returns the points where the excess is > 0,
/// worst first; the certifier proves them with intervals before it splits any box.
pub(super) fn search_violations(
    sys: &System,
    region: &[[f64; 2]],
    rate: f64,
    cond2_by_construction: bool,
) -> Vec<Vec<f64>> {
    use crate::core::model::system::Loop;
    let n = sys.n;
    let sampled: Vec<usize> = (0..region.len())
        .filter(|&i| region[i][1] > region[i][0])
        .collect();
    if sampled.is_empty() {
        return Vec::new();
    }
    let per = (4096f64.powf(1.0 / sampled.len() as f64).floor() as usize).max(2);
    let mut ev = sys.evaluator();
    let mut j = vec![0.0; n * n];
    // The excess on the side of x, and which side (+1 S⁺, −1 S⁻).
    let mut excess = |y: &[f64]| -> Option<(f64, i8)> {
        let (x, p) = y.split_at(n);
        ev.set_params(p);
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
