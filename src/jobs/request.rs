//! Work another instance of this program does for the UI: the web build's workers (Web
//! Workers running the same wasm). A [`Request`] names a job by plain data,
//! [`serve`](super::serve()) computes it in the worker and answers with bytes
//! ([`wire`](super::wire)), and the job takes the answer in ([`Remote::absorb`]): the
//! analysis of a window, the conditions over C_d, the worst over the hidden states, the
//! certificate, the synthesis, the metric search and a parameter plane's cells. Natively
//! the same functions run in the tests (an executor that serves requests in-process), so the protocol is checked without
//! a browser.

use serde::{Deserialize, Serialize};

use super::resumable::Resumable;
use crate::core::analysis::Slice;
use crate::core::design::synthesis::SynthesisOptions;
use crate::core::model::scenario::Scenario;
use crate::core::verify::certify::CertifyOptions;
use crate::core::verify::sweep::SweepSpec;

/// A job for a worker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// The analysis of a window: the μ maps of the open loop, F⁺ and F⁻, H, Σ and its
    /// classes, the nullclines and the equilibria over `slice` at `nx`×`ny`.
    Analysis {
        /// The system, as its scenario.
        scenario: Scenario,
        /// The window.
        slice: Slice,
        /// Columns.
        nx: usize,
        /// Rows.
        ny: usize,
    },
    /// The conditions of Theorem 3 over C_d on `grid` points per sampled axis.
    Conditions {
        /// The system, as its scenario.
        scenario: Scenario,
        /// Points per axis.
        grid: usize,
    },
    /// The worst over the hidden states of a window (n > 2) and its guard (answered as
    /// [`projection::encode`](super::projection::encode)'s bytes).
    Projection {
        /// The system, as its scenario.
        scenario: Scenario,
        /// The window.
        slice: Slice,
        /// Columns.
        nx: usize,
        /// Rows.
        ny: usize,
    },
    /// The certificate over C_d (answered as the JSON of its `Result<Certificate, String>`).
    Certify {
        /// The system, as its scenario.
        scenario: Scenario,
        /// The certifier's settings (its time budget runs in the worker).
        options: CertifyOptions,
    },
    /// A metric search (answered as the JSON of its `Result<MetricSearch, String>`).
    Metric {
        /// The system, as its scenario.
        scenario: Scenario,
        /// Points per axis.
        grid: usize,
    },
    /// A synthesis of u⁺ (answered as the JSON of its `Result<Synthesis, String>`).
    Synthesis {
        /// The system, as its scenario.
        scenario: Scenario,
        /// The synthesis settings.
        options: SynthesisOptions,
    },
    /// The cells of a parameter plane, all or shard `(k, of)` (answered as the JSON of
    /// `Result<Vec<SweepCell>, String>`).
    Sweep {
        /// The system, as its scenario.
        scenario: Scenario,
        /// The plane.
        spec: SweepSpec,
        /// Which shard, 1-based (None: every cell).
        shard: Option<(usize, usize)>,
    },
}

impl Request {
    /// Whether answering it may take seconds: the synthesis, the certificate and the
    /// metric search run to their time budgets, the worst over the hidden states samples
    /// them all. A map and the conditions check are sized to end within a fraction of a
    /// second (512² points, ~2e5 points over C_d).
    pub fn may_run_long(&self) -> bool {
        !matches!(self, Self::Analysis { .. } | Self::Conditions { .. })
    }
}

/// Why a worker's answer could not be used (the job then goes on in frames).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RemoteError {
    /// The worker failed (its message).
    #[error("the worker failed: {0}")]
    Worker(String),
    /// The answer does not have the shape the request asked for.
    #[error("the worker's answer is malformed: {0}")]
    Malformed(String),
}

/// A job that a worker can compute.
pub trait Remote: Resumable {
    /// The request that computes the job on a worker (None: nothing worth sending). Once
    /// its answer is absorbed, what is left of the job runs here.
    fn request(&mut self) -> Option<Request>;
    /// Takes in the worker's answer to [`request`](Self::request).
    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError>;
}
