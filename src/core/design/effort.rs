//! The peak effort of a law: sup over S̄⁺ ∩ C_d of max_j |u⁺_j(x)|, enclosed from both
//! sides by interval branch-and-bound.
//!
//! A box may meet S̄⁺ unless H's enclosure is < 0 on it; the upper bound is the largest
//! |u⁺_j| enclosure over the boxes that may (natural extension ∩ mean-value form, so it
//! tightens as boxes shrink), the lower bound the largest |u⁺_j| at a box centre or corner proved
//! to lie in S⁺ (H > 0 there in interval arithmetic). Best first: the box with the largest
//! upper bound is split, along the axis where u⁺ changes most across it, until the two
//! bounds meet to a relative tolerance or the box budget is spent. Where H has no
//! expressions to enclose (the automatic H of μ2 for n ≥ 3), the boxes are all of C_d's and
//! the result says so: the bound is still proved, over a larger set.

use std::collections::BinaryHeap;

use crate::core::expr::interval::{Decoration, Interval};
use crate::core::model::system::System;
use crate::core::verify::enclosure::{Enclosed, Enclosure, max_of};
use crate::core::verify::measure_expressions::switching_branches;

/// What the peak effort was taken over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EffortSet {
    /// S̄⁺ ∩ C_d, where u⁺ acts.
    #[default]
    ClosedSPlus,
    /// All of C_d: H could not be enclosed, so S̄⁺ is not known box by box.
    WholeBox,
}

/// The peak effort of a law, proved from above and attained from below.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct PeakEffort {
    /// A proved upper bound of sup max_j |u⁺_j| over the set (+∞ where u⁺ may be undefined).
    pub upper: f64,
    /// A value max_j |u⁺_j(x)| attained at a point of S⁺ ∩ C_d (0 when none was found; H > 0
    /// there is proved, or, for the set `WholeBox`, seen in floating point).
    pub lower: f64,
    /// That point.
    pub at: Option<Vec<f64>>,
    /// The set the supremum is over.
    pub over: EffortSet,
    /// Boxes evaluated.
    pub boxes: usize,
}

impl PeakEffort {
    /// One line for a report: "≤ U (proved over S̄⁺ ∩ C_d), ≥ L attained".
    pub fn describe(&self) -> String {
        let over = match self.over {
            EffortSet::ClosedSPlus => "S̄⁺ ∩ C_d",
            EffortSet::WholeBox => "all of C_d (S̄⁺ not enclosed for this H)",
        };
        format!(
            "peak |u⁺| ≤ {} (proved over {over}), ≥ {} (attained)",
            rounded(self.upper, 1.0),
            rounded(self.lower, -1.0)
        )
    }
}

/// `v` to six significant digits, rounded away from the claim it bounds: up (`dir` = 1)
/// for an upper bound, down (−1) for a lower one.
fn rounded(v: f64, dir: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let text = format!("{:.5e}", v * (1.0 + dir * 1e-5));
    let back: f64 = text.parse().unwrap_or(v);
    if (back - v) * dir >= 0.0 {
        text
    } else {
        format!("{v:e}")
    }
}

/// The relative gap at which the branch-and-bound stops.
const RELATIVE_GAP: f64 = 1e-7;

/// A box of the search, ordered by its upper bound.
struct Item {
    upper: f64,
    bx: Vec<Interval>,
    depth: u32,
}

impl PartialEq for Item {
    fn eq(&self, o: &Self) -> bool {
        self.upper.total_cmp(&o.upper).is_eq()
    }
}
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.upper.total_cmp(&o.upper)
    }
}

/// The compiled quantities: H's branches (if any), u⁺_j, and ∂u⁺_j/∂x_i as guards.
struct Peak<'a> {
    sys: &'a System,
    enc: Enclosure,
    nh: usize,
    m: usize,
    e: Enclosed,
}

impl<'a> Peak<'a> {
    fn new(sys: &'a System) -> Self {
        let (n, sym) = (sys.n, sys.symbolic());
        let mut graph = sym.graph.clone();
        let mut outputs = switching_branches(&mut graph, sys).unwrap_or_default();
        let nh = outputs.len();
        outputs.extend(sym.u_plus);
        let guards: Vec<_> = sym
            .u_plus
            .iter()
            .flat_map(|&u| (0..n).map(move |i| (u, i)))
            .collect::<Vec<_>>()
            .into_iter()
            .map(|(u, i)| graph.diff(u, i as u32))
            .collect();
        Self {
            sys,
            enc: Enclosure::with_guards(&mut graph, &outputs, &guards, n),
            nh,
            m: sym.u_plus.len(),
            e: Enclosed::default(),
        }
    }

    /// The upper bound on a box (None when the box provably misses S̄⁺).
    fn upper(&mut self, bx: &[Interval]) -> Option<f64> {
        self.enc.enclose(bx, &mut self.e);
        let (nh, m) = (self.nh, self.m);
        if nh > 0 && self.e.weakest(0..nh) != Decoration::Undefined {
            let h = max_of(&self.e.values[..nh]);
            if h.hi < 0.0 {
                return None;
            }
        }
        if self.e.weakest(nh..nh + m) == Decoration::Undefined {
            return Some(f64::INFINITY);
        }
        let top = self.e.values[nh..nh + m]
            .iter()
            .map(|u| u.abs().hi)
            .fold(0.0, f64::max);
        Some(if top.is_nan() { f64::INFINITY } else { top })
    }

    /// The axis along which u⁺ may change most across the box (its derivative's
    /// magnitude times the side), from the guards of the last [`Self::upper`]; the widest
    /// side relative to C_d where the derivatives are unbounded.
    fn split_axis(&self, bx: &[Interval], region: &[[f64; 2]]) -> Option<usize> {
        let (n, nh, m) = (self.sys.n, self.nh, self.m);
        let free = (0..n).filter(|&i| bx[i].width() > 0.0);
        let change = |i: usize| {
            (0..m)
                .map(|j| {
                    let d = self.e.values[nh + m + j * n + i];
                    d.lo.abs().max(d.hi.abs()) * bx[i].width()
                })
                .fold(0.0, f64::max)
        };
        let relative = |i: usize| bx[i].width() / (region[i][1] - region[i][0]);
        let finite = (0..n).all(|i| change(i).is_finite());
        if finite && free.clone().any(|i| change(i) > 0.0) {
            free.max_by(|&a, &b| change(a).total_cmp(&change(b)))
        } else {
            free.max_by(|&a, &b| relative(a).total_cmp(&relative(b)))
        }
    }

    /// max_j |u⁺_j| at a point of the box proved to lie in S̄⁺: the centre, or the corner
    /// uphill from it (each coordinate at the end where |u⁺_j| grows, for the j largest at
    /// the centre), where a peak on C_d's boundary lies.
    fn attained(&mut self, bx: &[Interval]) -> Option<(f64, Vec<f64>)> {
        let c: Vec<f64> = bx.iter().map(|v| v.mid()).collect();
        let (n, nh, m) = (self.sys.n, self.nh, self.m);
        let at_centre = self.at(&c);
        let j = (0..m).max_by(|&a, &b| {
            let v = |k: usize| self.e.values[nh + k].mid().abs();
            v(a).total_cmp(&v(b))
        })?;
        let up = self.e.values[nh + j].mid().signum();
        let corner: Vec<f64> = (0..n)
            .map(|i| {
                let d = self.e.values[nh + m + j * n + i].mid() * up;
                if d > 0.0 {
                    bx[i].hi
                } else if d < 0.0 {
                    bx[i].lo
                } else {
                    c[i]
                }
            })
            .collect();
        let at_corner = self.at(&corner);
        match (at_centre, at_corner) {
            (Some(a), Some(b)) => Some(if b.0 > a.0 { b } else { a }),
            (a, b) => a.or(b),
        }
    }

    /// max_j |u⁺_j(x)| (its proved lower end) if x is proved to lie in S⁺ (H > 0 there;
    /// in floating point where H has no expressions).
    fn at(&mut self, x: &[f64]) -> Option<(f64, Vec<f64>)> {
        let (nh, m) = (self.nh, self.m);
        self.enc.at_point(x, &mut self.e);
        let in_s_plus = if nh > 0 {
            self.e.weakest(0..nh) != Decoration::Undefined && max_of(&self.e.values[..nh]).lo > 0.0
        } else {
            self.sys.evaluator().h_value(x) > 0.0
        };
        if !in_s_plus || self.e.weakest(nh..nh + m) == Decoration::Undefined {
            return None;
        }
        let v = self.e.values[nh..nh + m]
            .iter()
            .map(|u| u.abs().lo)
            .fold(0.0, f64::max);
        v.is_finite().then(|| (v, x.to_vec()))
    }
}

/// The peak effort of the system's u⁺ over S̄⁺ ∩ C_d, within `max_boxes` boxes.
pub(crate) fn peak_effort(sys: &System, max_boxes: usize) -> PeakEffort {
    let region = sys.scenario.region_box();
    let mut peak = Peak::new(sys);
    let over = if peak.nh > 0 {
        EffortSet::ClosedSPlus
    } else {
        EffortSet::WholeBox
    };
    let root: Vec<Interval> = region
        .iter()
        .map(|[lo, hi]| Interval::new(*lo, *hi))
        .collect();
    let mut heap = BinaryHeap::new();
    let (mut lower, mut at) = (0.0f64, None);
    let mut boxes = 1;
    if let Some(upper) = peak.upper(&root) {
        let axis = peak.split_axis(&root, &region);
        heap.push((
            Item {
                upper,
                bx: root,
                depth: 0,
            },
            axis,
        ));
    }
    while let Some((item, axis)) = heap.pop() {
        if let Some((v, c)) = peak.attained(&item.bx)
            && v > lower
        {
            (lower, at) = (v, Some(c));
        }
        let settled = item.upper - lower <= RELATIVE_GAP * item.upper.abs();
        let Some(k) = axis.filter(|_| !settled && boxes + 2 <= max_boxes && item.depth < 60) else {
            heap.push((item, None));
            break;
        };
        let mid = item.bx[k].mid();
        for half in [
            Interval::new(item.bx[k].lo, mid),
            Interval::new(mid, item.bx[k].hi),
        ] {
            let mut child = item.bx.clone();
            child[k] = half;
            boxes += 1;
            if let Some(upper) = peak.upper(&child) {
                let axis = peak.split_axis(&child, &region);
                heap.push((
                    Item {
                        upper: upper.min(item.upper),
                        bx: child,
                        depth: item.depth + 1,
                    },
                    axis,
                ));
            }
        }
    }
    // Every box that may meet S̄⁺ is in the heap: the largest upper bound covers them all.
    let upper = heap.peek().map_or(0.0, |(i, _)| i.upper).max(lower);
    PeakEffort {
        upper,
        lower,
        at,
        over,
        boxes,
    }
}
