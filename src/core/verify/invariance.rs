//! Forward invariance of a box and the largest certified box around a point.
//!
//! Theorem 3 needs C_d to be forward invariant. For a box this is Nagumo's condition on
//! each face: on the face x_i = hi_i the active field has F_i ≤ 0, on x_i = lo_i it has
//! F_i ≥ 0. The active field is F⁺ where H > 0 and F⁻ where H < 0; where a face meets Σ
//! both must point inward (then so does every Filippov convex combination). Each face is
//! checked by the same interval branch-and-bound as the conditions ([`crate::core::verify::certify`]),
//! with proved outward points as counterexamples.
//!
//! Non-strict inequalities (F_i ≤ 0 on the face, a field tangent to it allowed) prove
//! nothing without unique solutions: ẋ = −|x|^0.6 vanishes at x = 0 yet leaves [0, 1]. So a
//! face box is judged non-strictly only where the fields that may act on it are proved
//! Lipschitz there (continuous, with every entry of their Jacobian enclosed by a bounded
//! interval: the distance to the box then obeys d' ≤ L d, and Gronwall keeps it 0), and
//! strictly (F_i < 0, continuous) elsewhere; a box that meets neither stays undecided, and
//! the result says why.

use web_time::Instant;

use crate::core::expr::interval::{Decoration, Interval};
use crate::core::model::system::System;
use crate::core::verify::certify::{Certifier, CertifyOptions, Verdict};
use crate::core::verify::enclosure::{Enclosed, Enclosure, max_of};
use crate::core::verify::error::CertifyError;
use crate::core::verify::measure_expressions::switching_branches;

/// A point on a face where the field provably points out of the box.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outward {
    /// The point.
    pub x: Vec<f64>,
    /// The uncertain parameters' values there (in [`System::uncertain_params`] order; empty
    /// without uncertain parameters).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub params: Vec<f64>,
    /// The state whose face it is on.
    pub state: String,
    /// "lower" or "upper".
    pub side: &'static str,
    /// F_i there (an enclosure; its sign is the wrong one).
    pub f_i: [f64; 2],
}

/// Outcome of the invariance check.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Invariance {
    /// Certified (every face points inward), counterexample (an outward point), undecided.
    pub verdict: Verdict,
    /// The first outward point found.
    pub outward: Option<Outward>,
    /// Face boxes evaluated.
    pub evaluated: usize,
    /// States without a range (held fixed) have no faces: the check is on the slice.
    pub fixed_states: Vec<String>,
    /// What the verdict rests on, and why face boxes stayed undecided.
    pub notes: Vec<String>,
    /// The uncertain parameters' ranges the verdict holds over (every value in them).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub parameter_ranges: Vec<(String, [f64; 2])>,
}

/// Why a face box could not be shown to point inward.
#[derive(Debug, Clone, Copy, Default)]
struct FaceTally {
    /// Face boxes where the field was tangent somewhere (non-strictly inward) but not proved
    /// Lipschitz, so only a strict inequality would do.
    not_lipschitz: usize,
    /// Face boxes where a field that may act may be undefined or jump.
    discontinuous: usize,
    /// Face boxes left when the depth or time budget ran out (or with nothing to split).
    budget: usize,
}

impl FaceTally {
    fn notes(&self, verdict: Verdict) -> Vec<String> {
        let mut notes = vec![
            "Nagumo's condition on every face: non-strict (tangent fields allowed) only on face boxes where F± are proved Lipschitz (continuous, Jacobian enclosed by bounded intervals), strict elsewhere".to_string(),
        ];
        if verdict == Verdict::Undecided && self.not_lipschitz > 0 {
            notes.push(format!(
                "undecided where the field is tangent to the face there and not proved Lipschitz (unbounded or undefined Jacobian), so solutions may not be unique and a tangent field proves nothing ({} face box evaluations)",
                self.not_lipschitz
            ));
        }
        if verdict == Verdict::Undecided && self.discontinuous > 0 {
            notes.push(format!(
                "undecided where a field that may act may be undefined or jump ({} face box evaluations)",
                self.discontinuous
            ));
        }
        if verdict == Verdict::Undecided && self.budget > 0 {
            notes.push(format!(
                "undecided where the budget ran out before the field was proved inward or outward (depth or time: {} face boxes)",
                self.budget
            ));
        }
        notes
    }
}

/// Checks that the field points into the box `region` (one range per state) on all of its
/// faces, for every value of the uncertain parameters in their ranges.
pub fn check_invariance(
    sys: &System,
    region: &[[f64; 2]],
    max_depth: u32,
    time_limit_secs: f64,
) -> Result<Invariance, CertifyError> {
    let mut full = region[..sys.n.min(region.len())].to_vec();
    full.extend(sys.uncertain_params().iter().map(|(_, _, r)| *r));
    let parameter_ranges: Vec<(String, [f64; 2])> = sys
        .uncertain_params()
        .iter()
        .map(|(k, _, r)| (k.clone(), *r))
        .collect();
    let mut faces = FaceSearch::new(sys, &full, max_depth, time_limit_secs)?;
    let notes = |faces: &FaceSearch, verdict| {
        let mut notes = faces.tally.notes(verdict);
        if !parameter_ranges.is_empty() {
            notes.push(format!(
                "over the plant's uncertain parameters: {}",
                crate::core::verify::certify::parameter_qualifier(&parameter_ranges)
            ));
        }
        notes
    };
    let fixed_states = (0..sys.n)
        .filter(|&i| region[i][1] <= region[i][0])
        .map(|i| sys.scenario.states[i].clone())
        .collect();
    for i in (0..sys.n).filter(|&i| region[i][1] > region[i][0]) {
        for (side, value, sign) in [("lower", region[i][0], 1.0), ("upper", region[i][1], -1.0)] {
            if let Some(outward) = faces.face(i, side, value, sign) {
                return Ok(Invariance {
                    verdict: Verdict::Counterexample,
                    outward: Some(outward),
                    evaluated: faces.evaluated,
                    fixed_states,
                    notes: notes(&faces, Verdict::Counterexample),
                    parameter_ranges,
                });
            }
        }
    }
    let verdict = if faces.undecided {
        Verdict::Undecided
    } else {
        Verdict::Certified
    };
    Ok(Invariance {
        verdict,
        outward: None,
        evaluated: faces.evaluated,
        fixed_states,
        notes: notes(&faces, verdict),
        parameter_ranges,
    })
}

/// The branch-and-bound over the faces of a box: H's branches, then F⁺ and F⁻, enclosed
/// over face boxes (split along their widest free side) until each points inward.
struct FaceSearch<'a> {
    sys: &'a System,
    region: &'a [[f64; 2]],
    enc: Enclosure,
    e: Enclosed,
    /// The enclosure on a face box's neighbourhood.
    near: Enclosed,
    /// Number of H's branches (the outputs before F⁺ and F⁻, then the guards: ∂F⁺/∂x and
    /// ∂F⁻/∂x, n² each).
    nh: usize,
    tally: FaceTally,
    max_depth: u32,
    time_limit_secs: f64,
    started: Instant,
    /// Face boxes evaluated.
    evaluated: usize,
    /// Whether some face box was left undecided (depth, time, nothing to split).
    undecided: bool,
}

impl<'a> FaceSearch<'a> {
    fn new(
        sys: &'a System,
        region: &'a [[f64; 2]],
        max_depth: u32,
        time_limit_secs: f64,
    ) -> Result<Self, CertifyError> {
        let sym = sys.symbolic();
        let mut graph = sym.graph.clone();
        let mut outputs = switching_branches(&mut graph, sys)?;
        let nh = outputs.len();
        outputs.extend(sym.field_plus);
        outputs.extend(sym.field_minus);
        let guards: Vec<_> = sym.jac_plus.iter().chain(sym.jac_minus).copied().collect();
        Ok(Self {
            sys,
            region,
            enc: Enclosure::with_guards(&mut graph, &outputs, &guards, region.len()),
            e: Enclosed::default(),
            near: Enclosed::default(),
            nh,
            tally: FaceTally::default(),
            max_depth,
            time_limit_secs,
            started: Instant::now(),
            evaluated: 0,
            undecided: false,
        })
    }

    /// Checks the face x_i = value (sign +1 on the lower face, −1 on the upper: sign · F_i ≥ 0
    /// is inward); a proved outward point ends the search.
    fn face(&mut self, i: usize, side: &'static str, value: f64, sign: f64) -> Option<Outward> {
        let mut face: Vec<Interval> = self
            .region
            .iter()
            .map(|r| Interval::new(r[0], r[1]))
            .collect();
        face[i] = Interval::point(value);
        let mut queue = std::collections::VecDeque::from([(face, 0u32)]);
        while let Some((bx, depth)) = queue.pop_front() {
            if self.started.elapsed().as_secs_f64() > self.time_limit_secs {
                self.undecided = true;
                self.tally.budget += 1 + queue.len();
                break;
            }
            self.evaluated += 1;
            if self.inward_on(&bx, i, sign) {
                continue;
            }
            if let Some(outward) = self.outward_at_centre(&bx, i, side, sign) {
                return Some(outward);
            }
            if depth >= self.max_depth {
                self.undecided = true;
                self.tally.budget += 1;
                continue;
            }
            match self.split(bx, i) {
                Some((a, b)) => {
                    queue.push_back((a, depth + 1));
                    queue.push_back((b, depth + 1));
                }
                None => {
                    self.undecided = true;
                    self.tally.budget += 1;
                }
            }
        }
        None
    }

    /// The box widened by a few ulps (and 1e-9 of C_d's side) in every coordinate: a
    /// neighbourhood in Rⁿ, outside C_d too. Decorations on a box describe the function
    /// restricted to that box, so what must hold near a face or a point (continuity, a
    /// Lipschitz bound, which field acts) is judged on its neighbourhood.
    fn neighbourhood(&self, bx: &[Interval]) -> Vec<Interval> {
        bx.iter()
            .zip(self.region)
            .map(|(v, [lo, hi])| {
                let scale = v.lo.abs().max(v.hi.abs()).max(f64::MIN_POSITIVE);
                let eps = (1e-9 * (hi - lo).abs()).max(8.0 * f64::EPSILON * scale);
                Interval::new(v.lo - eps, v.hi + eps)
            })
            .collect()
    }

    /// Whether the active field provably points inward on the whole face box: F⁺ where H
    /// may be ≥ 0, F⁻ where it may be ≤ 0 near the box; each continuous near it, and
    /// strictly inward on it unless it is proved Lipschitz near it.
    fn inward_on(&mut self, bx: &[Interval], i: usize, sign: f64) -> bool {
        let (n, nh) = (self.sys.n, self.nh);
        let near = self.neighbourhood(bx);
        self.enc.enclose(&near, &mut self.near);
        self.enc.enclose(bx, &mut self.e);
        let (e, near) = (&self.e, &self.near);
        if near.weakest(0..nh) != Decoration::Continuous {
            self.tally.discontinuous += 1;
            return false;
        }
        let h = max_of(&near.values[..nh]);
        // Each side that may act: (its F_i output, its Jacobian's guards).
        let guards = nh + 2 * n;
        let sides = [
            (h.hi >= 0.0, nh + i, guards..guards + n * n),
            (h.lo <= 0.0, nh + n + i, guards + n * n..guards + 2 * n * n),
        ];
        for (acts, k, jac) in sides {
            if !acts {
                continue;
            }
            if near.decorations[k] != Decoration::Continuous {
                self.tally.discontinuous += 1;
                return false;
            }
            let f = e.values[k];
            let lipschitz = near.weakest(jac.clone()) >= Decoration::Defined
                && near.values[jac].iter().all(|v| v.is_bounded());
            let strictly = if sign > 0.0 { f.lo > 0.0 } else { f.hi < 0.0 };
            let tangent_allowed = if sign > 0.0 { f.lo >= 0.0 } else { f.hi <= 0.0 };
            if strictly {
                continue;
            }
            if !tangent_allowed {
                return false;
            }
            if !lipschitz {
                self.tally.not_lipschitz += 1;
                return false;
            }
        }
        true
    }

    /// A proved outward point at the box's centre: where H and the whole acting field (every
    /// component, not only F_i: a solution must exist there) are continuous on a
    /// neighbourhood of the point and F_i points out on all of it, a trajectory from the
    /// point leaves the box.
    fn outward_at_centre(
        &mut self,
        bx: &[Interval],
        i: usize,
        side: &'static str,
        sign: f64,
    ) -> Option<Outward> {
        let (n, nh) = (self.sys.n, self.nh);
        let c: Vec<f64> = bx.iter().map(|v| v.mid()).collect();
        let point: Vec<Interval> = c.iter().map(|&v| Interval::point(v)).collect();
        let near = self.neighbourhood(&point);
        self.enc.enclose(&near, &mut self.e);
        let e = &self.e;
        let hc = max_of(&e.values[..nh]);
        let outward = |f: Interval| if sign > 0.0 { f.hi < 0.0 } else { f.lo > 0.0 };
        let (fpc, fmc) = (e.values[nh + i], e.values[nh + n + i]);
        let continuous = |first: usize| {
            e.weakest(0..nh) == Decoration::Continuous
                && e.weakest(first..first + n) == Decoration::Continuous
        };
        let f = if hc.lo > 0.0 && outward(fpc) && continuous(nh) {
            fpc
        } else if hc.hi < 0.0 && outward(fmc) && continuous(nh + n) {
            fmc
        } else {
            return None;
        };
        let mut x = c;
        let params = x.split_off(n);
        Some(Outward {
            x,
            params,
            state: self.sys.scenario.states[i].clone(),
            side,
            f_i: [f.lo, f.hi],
        })
    }

    /// Splits the widest free side (relative to C_d) of a face box of face i.
    fn split(&self, bx: Vec<Interval>, i: usize) -> Option<(Vec<Interval>, Vec<Interval>)> {
        let region = self.region;
        let k = (0..bx.len())
            .filter(|&k| k != i && bx[k].hi > bx[k].lo)
            .max_by(|&a, &b| {
                let wa = bx[a].width() / (region[a][1] - region[a][0]);
                let wb = bx[b].width() / (region[b][1] - region[b][0]);
                wa.total_cmp(&wb)
            })?;
        let mid = bx[k].mid();
        let (mut a, mut b) = (bx.clone(), bx);
        a[k] = Interval::new(a[k].lo, mid);
        b[k] = Interval::new(mid, b[k].hi);
        Some((a, b))
    }
}

/// The largest box p ± r·s (s = half the sides of C_d) on which the conditions are
/// certified, by bisection on r, with the invariance of the box found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LargestBox {
    /// The box, one `[lo, hi]` per state (empty when not even a tiny box certifies).
    pub region: Vec<[f64; 2]>,
    /// r relative to C_d's half sides.
    pub scale: f64,
    /// Whether the field points into it.
    pub invariance: Option<Invariance>,
    /// Certification runs used.
    pub tries: usize,
    /// Wall-clock time.
    pub elapsed_secs: f64,
}

/// A resumable search for the largest certified box around a point (the playground steps
/// it a frame slice at a time).
pub struct BoxGrower {
    sys: std::sync::Arc<System>,
    centre: Vec<f64>,
    half: Vec<f64>,
    opts: CertifyOptions,
    /// Certified scale, failed scale.
    lo: f64,
    hi: f64,
    current: Option<(f64, Certifier)>,
    tries: usize,
    max_tries: usize,
    started: Instant,
}

impl BoxGrower {
    /// Starts at the point `centre`; scales are searched in (0, r_max].
    pub fn new(
        sys: std::sync::Arc<System>,
        centre: &[f64],
        r_max: f64,
        opts: CertifyOptions,
    ) -> Result<Self, CertifyError> {
        let region = sys.scenario.region_box();
        let half: Vec<f64> = region.iter().map(|r| 0.5 * (r[1] - r[0])).collect();
        let mut g = Self {
            sys,
            centre: centre.to_vec(),
            half,
            opts: CertifyOptions {
                stop_at_counterexample: true,
                ..opts
            },
            lo: 0.0,
            hi: r_max,
            current: None,
            tries: 0,
            max_tries: 14,
            started: Instant::now(),
        };
        g.start(r_max)?;
        Ok(g)
    }

    fn region_at(&self, r: f64) -> Vec<[f64; 2]> {
        self.centre
            .iter()
            .zip(&self.half)
            .map(|(&c, &h)| [c - r * h, c + r * h])
            .collect()
    }

    fn start(&mut self, r: f64) -> Result<(), CertifyError> {
        let region = self.region_at(r);
        let c = Certifier::over_box(&self.sys, &region, self.opts.clone())?;
        self.current = Some((r, c));
        self.tries += 1;
        Ok(())
    }

    /// Works for about `secs`; returns the result when the search is over.
    pub fn step_for(&mut self, secs: f64) -> Option<LargestBox> {
        let t0 = Instant::now();
        while t0.elapsed().as_secs_f64() < secs {
            let (r, c) = self.current.as_mut()?;
            let r = *r;
            if !c.step(64) {
                continue;
            }
            let (_, c) = self.current.take()?;
            let cert = c.finish();
            if cert.verdict == Verdict::Certified {
                self.lo = r;
            } else {
                self.hi = r;
            }
            let done = self.tries >= self.max_tries || (self.hi - self.lo) <= 1e-3 * self.hi;
            if done || (self.lo == r && r >= self.hi) {
                return Some(self.result());
            }
            let next = if self.lo == 0.0 && self.tries < 4 {
                // Shrink fast until something certifies.
                self.hi / 8.0
            } else {
                0.5 * (self.lo + self.hi)
            };
            if self.start(next).is_err() {
                return Some(self.result());
            }
        }
        None
    }

    fn result(&self) -> LargestBox {
        let region = if self.lo > 0.0 {
            self.region_at(self.lo)
        } else {
            Vec::new()
        };
        let invariance = (!region.is_empty())
            .then(|| check_invariance(&self.sys, &region, 24, 2.0).ok())
            .flatten();
        LargestBox {
            region,
            scale: self.lo,
            invariance,
            tries: self.tries,
            elapsed_secs: self.started.elapsed().as_secs_f64(),
        }
    }
}

/// Runs [`BoxGrower`] to the end.
pub fn largest_box(
    sys: std::sync::Arc<System>,
    centre: &[f64],
    r_max: f64,
    opts: CertifyOptions,
) -> Result<LargestBox, CertifyError> {
    let mut g = BoxGrower::new(sys, centre, r_max, opts)?;
    loop {
        if let Some(r) = g.step_for(1.0) {
            return Ok(r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::model::shipped::shipped;

    #[test]
    fn example1_box_is_not_invariant_on_the_left_face() {
        // On x1 = −10 the closed loop has ẋ1 = 40 + u⁺ = 40 − 10·x2 < 0 for x2 > 4.
        let sys = System::new(&shipped("example1")).unwrap();
        let inv = check_invariance(&sys, &sys.scenario.region_box(), 24, 5.0).unwrap();
        assert_eq!(inv.verdict, Verdict::Counterexample);
        let o = inv.outward.unwrap();
        assert_eq!((o.state.as_str(), o.side), ("x1", "lower"));
        assert!(o.x[1] > 4.0);
    }

    #[test]
    fn a_contracting_linear_field_keeps_a_centred_box() {
        let sc = crate::core::model::scenario::Scenario::from_toml(
            r#"
states = ["x1", "x2"]
f = ["-x1 + 0.5*x2", "-2*x2"]
[measure]
c_bar = 0.25
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
        )
        .unwrap();
        let sys = System::new(&sc).unwrap();
        let inv = check_invariance(&sys, &sc.region_box(), 24, 5.0).unwrap();
        assert_eq!(inv.verdict, Verdict::Certified);
    }
}
