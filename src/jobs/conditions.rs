//! The three conditions of Theorem 3 over C_d for one system as a job ([`ConditionsJob`],
//! the resumable [`ConditionsCheck`] in chunks): its own job, since a new window does not
//! change it. On the web one worker's request, answered as the report's JSON.

use std::sync::Arc;

use super::request::{Remote, RemoteError, Request};
use super::resumable::{Resumable, within_budget};
use crate::core::analysis::{ConditionsCheck, ConditionsReport};
use crate::core::model::system::System;

/// The three conditions of Theorem 3 over C_d, for the system they were checked for.
#[derive(Debug, Clone)]
pub struct Checked {
    /// The system checked.
    pub system: Arc<System>,
    /// The check's report.
    pub report: ConditionsReport,
}

/// The conditions of Theorem 3 over C_d for one system, resumable
/// ([`ConditionsCheck`] in chunks).
pub struct ConditionsJob {
    sys: Arc<System>,
    grid: usize,
    check: ConditionsCheck,
    /// A worker's report.
    answered: Option<ConditionsReport>,
}

impl ConditionsJob {
    /// The check of `sys` on a grid of at most ~2e5 points (161² in 2-D, 58³ in 3-D, 21⁴
    /// in 4-D), so that it stays interactive.
    pub fn new(sys: Arc<System>) -> Self {
        let grid = (2.0e5f64.powf(1.0 / sys.n as f64).floor() as usize).clamp(3, 161);
        let check = ConditionsCheck::new(&sys, grid);
        Self {
            sys,
            grid,
            check,
            answered: None,
        }
    }
}

impl Resumable for ConditionsJob {
    type Output = Checked;

    fn advance(&mut self, budget_secs: f64) -> bool {
        if self.answered.is_some() {
            return true;
        }
        let chunks = if budget_secs >= 0.02 {
            2 * rayon::current_num_threads()
        } else {
            1
        };
        let (check, sys) = (&mut self.check, &self.sys);
        within_budget(budget_secs, || check.advance(sys, chunks))
    }

    fn progress(&self) -> Option<f32> {
        Some(self.check.progress())
    }

    fn finish(self) -> Checked {
        let report = match self.answered {
            Some(report) => report,
            None => self.check.finish(&self.sys),
        };
        Checked {
            report,
            system: self.sys,
        }
    }
}

/// The whole check on one worker.
impl Remote for ConditionsJob {
    fn request(&mut self) -> Option<Request> {
        Some(Request::Conditions {
            scenario: self.sys.scenario.clone(),
            grid: self.grid,
        })
    }

    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError> {
        self.answered = Some(conditions_report(reply)?);
        Ok(())
    }
}

/// The conditions report in a worker's answer.
fn conditions_report(bytes: &[u8]) -> Result<ConditionsReport, RemoteError> {
    serde_json::from_slice(bytes).map_err(|e| RemoteError::Malformed(e.to_string()))
}
