//! Proofs on small boxes, one question each: do all three conditions of Theorem 3 hold at
//! every point of this box? The projection map's guard (a cell of a plane × the hidden
//! states' ranges in C_d): a bisection within a budget of judgements, with the certifier's
//! own judgement of a box. `true` is a proof; `false` says nothing.

use super::certify::Quantities;
use super::enclosure::Enclosed;
use super::error::CertifyError;
use crate::core::expr::interval::Interval;
use crate::core::model::system::System;

/// The judgement of boxes for one system and rate, with its work space.
#[derive(Debug, Clone)]
pub struct Guard {
    q: Quantities,
    /// C_d's side lengths: boxes are split along their widest side relative to these.
    scale: Vec<f64>,
    work: Enclosed,
    near_sigma: Enclosed,
}

impl Guard {
    /// The guard of `sys` at the certified rate c̄ − `delta`.
    pub fn new(sys: &System, delta: f64) -> Result<Self, CertifyError> {
        let scale = sys
            .scenario
            .region_box()
            .iter()
            .map(|r| (r[1] - r[0]).abs().max(f64::MIN_POSITIVE))
            .collect();
        Ok(Self {
            q: Quantities::new(sys, delta)?,
            scale,
            work: Enclosed::default(),
            near_sigma: Enclosed::default(),
        })
    }

    /// Whether the conditions hold on every point of `region` (one `[lo, hi]` per state),
    /// proved by judging it and, where that is not enough, its halves, at most `max_boxes`
    /// judgements in all. False as soon as a box provably fails or meets a structural
    /// obstacle (splitting cannot help), or the budget is spent.
    pub fn proves(&mut self, region: &[[f64; 2]], max_boxes: usize) -> bool {
        let mut stack = vec![
            region
                .iter()
                .map(|r| Interval::new(r[0], r[1]))
                .collect::<Vec<_>>(),
        ];
        let mut judged = 0;
        while let Some(bx) = stack.pop() {
            if judged == max_boxes {
                return false;
            }
            judged += 1;
            let j = self.q.judge(&bx, &mut self.work, &mut self.near_sigma);
            if j.excess <= 0.0 {
                continue;
            }
            if j.fails_with.is_some() || j.obstacle.is_some_and(|o| o.structural()) {
                return false;
            }
            let widest = (0..bx.len())
                .max_by(|&a, &b| {
                    let w = |i: usize| (bx[i].hi - bx[i].lo) / self.scale[i];
                    w(a).total_cmp(&w(b))
                })
                .filter(|&i| bx[i].hi > bx[i].lo);
            let Some(i) = widest else { return false };
            let mid = bx[i].mid();
            let (mut lo, mut hi) = (bx.clone(), bx);
            lo[i] = Interval::new(lo[i].lo, mid);
            hi[i] = Interval::new(mid, hi[i].hi);
            stack.push(hi);
            stack.push(lo);
        }
        true
    }
}
