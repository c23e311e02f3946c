//! The largest-box search (the invariance [`BoxGrower`]) as a job, advanced by the
//! grower's own time-budgeted steps (the UI runs it a slice per frame).

use super::resumable::Resumable;
use crate::core::verify::invariance::{BoxGrower, LargestBox};

/// The largest-box search as a [`Resumable`].
pub struct GrowJob {
    grower: BoxGrower,
    found: Option<LargestBox>,
}

impl GrowJob {
    /// The job of a started search.
    pub fn new(grower: BoxGrower) -> Self {
        Self {
            grower,
            found: None,
        }
    }
}

impl Resumable for GrowJob {
    type Output = LargestBox;

    fn advance(&mut self, budget_secs: f64) -> bool {
        if self.found.is_none() {
            self.found = self.grower.step_for(budget_secs);
        }
        self.found.is_some()
    }

    fn finish(mut self) -> LargestBox {
        while !self.advance(f64::INFINITY) {}
        self.found.expect("advance said done")
    }
}
