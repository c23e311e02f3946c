//! The synthesis of a law and the metric search as jobs: neither is resumable (one LP or
//! cone-program chain), so each runs whole where it is advanced ([`OneShot`]): a worker
//! thread natively, a web worker in the browser (answered as the JSON of its result).

use super::request::{Remote, RemoteError, Request};
use super::resumable::Resumable;
use crate::core::design::metric::{MetricSearch, search_metric};
use crate::core::design::synthesis::{Synthesis, SynthesisOptions, synthesize};
use crate::core::model::scenario::Scenario;

/// A computation that is not resumable (one LP or cone-program chain), so it runs whole
/// where it is advanced — a worker thread natively, a web worker in the browser (where the
/// page's thread must not wait for it): the synthesis and the metric search.
pub struct OneShot<T> {
    request: Request,
    compute: Option<Box<dyn FnOnce() -> Result<T, String> + Send>>,
    out: Option<Result<T, String>>,
}

/// The synthesis of a law.
pub type SynthesisJob = OneShot<Synthesis>;
/// The metric search.
pub type MetricJob = OneShot<MetricSearch>;

impl OneShot<Synthesis> {
    /// The synthesis of a law for `scenario`.
    pub fn synthesis(scenario: Scenario, options: SynthesisOptions) -> Self {
        Self {
            request: Request::Synthesis {
                scenario: scenario.clone(),
                options: options.clone(),
            },
            compute: Some(Box::new(move || {
                synthesize(&scenario, &options).map_err(|e| e.to_string())
            })),
            out: None,
        }
    }
}

impl OneShot<MetricSearch> {
    /// The metric search for `scenario` on `grid` points per axis.
    pub fn metric(scenario: Scenario, grid: usize) -> Self {
        Self {
            request: Request::Metric {
                scenario: scenario.clone(),
                grid,
            },
            compute: Some(Box::new(move || {
                search_metric(&scenario, grid).map_err(|e| e.to_string())
            })),
            out: None,
        }
    }
}

impl<T: Send + serde::de::DeserializeOwned + 'static> Resumable for OneShot<T> {
    type Output = Result<T, String>;

    fn advance(&mut self, _budget_secs: f64) -> bool {
        if self.out.is_none()
            && let Some(compute) = self.compute.take()
        {
            self.out = Some(compute());
        }
        true
    }

    fn finish(mut self) -> Self::Output {
        self.advance(f64::INFINITY);
        self.out.take().expect("advance stores the outcome")
    }
}

impl<T: Send + serde::de::DeserializeOwned + 'static> Remote for OneShot<T> {
    fn request(&mut self) -> Option<Request> {
        Some(self.request.clone())
    }

    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError> {
        let out =
            serde_json::from_slice(reply).map_err(|e| RemoteError::Malformed(e.to_string()))?;
        self.out = Some(out);
        Ok(())
    }
}
