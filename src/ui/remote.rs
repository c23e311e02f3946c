//! Work another instance of this program does for the UI: the web build's workers (Web
//! Workers running the same wasm). A [`Request`] names a part of a job by plain data,
//! [`serve`] computes it in the worker and answers with bytes, and the job takes the answer
//! in ([`Remote::absorb`]). Natively the same functions run in the tests (a platform that
//! serves requests in-process), so the protocol is checked without a browser.
//!
//! Maps travel as little-endian f64 rows (a typed array on the web, transferred, not
//! copied); the conditions report as JSON (floats round-trip exactly).

use serde::{Deserialize, Serialize};

use super::background::Job;
use crate::core::analysis::{self, ConditionsReport, Slice};
use crate::core::design::synthesis::{SynthesisOptions, synthesize};
use crate::core::model::scenario::Scenario;
use crate::core::model::system::{Loop, System};

/// A part of a job for a worker.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Rows `rows[0]..rows[1]` of the μ maps of the open loop, F⁺ and F⁻ and, for a typed
    /// switching function, of H, over `slice` at `nx`×`ny`.
    MapRows {
        /// The system, as its scenario.
        scenario: Scenario,
        /// The window.
        slice: Slice,
        /// Columns.
        nx: usize,
        /// Rows of the whole map.
        ny: usize,
        /// The band of rows of this part.
        rows: [usize; 2],
    },
    /// The conditions of Theorem 3 over C_d on `grid` points per sampled axis.
    Conditions {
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

/// A job whose parts can be computed by workers.
pub trait Remote: Job {
    /// The parts to send to up to `workers` workers (empty: nothing worth sending). Once
    /// every part's answer is absorbed, what is left of the job runs here.
    fn requests(&mut self, workers: usize) -> Vec<Request>;
    /// Takes in the answer to part `part` of [`requests`](Self::requests).
    fn absorb(&mut self, part: usize, reply: &[u8]) -> Result<(), RemoteError>;
}

/// An answer on its way from a worker; dropping it tells the platform nobody waits for it.
pub trait Reply {
    /// The answer, once it has arrived.
    fn take(&mut self) -> Option<Result<Vec<u8>, String>>;
}

/// Computes a request (in a worker).
pub fn serve(request: &Request) -> Result<Vec<u8>, String> {
    match request {
        Request::MapRows {
            scenario,
            slice,
            nx,
            ny,
            rows,
        } => {
            let sys = System::new(scenario).map_err(|e| e.to_string())?;
            let (nx, ny) = (*nx, *ny);
            if rows[0] > rows[1] || rows[1] > ny || slice.base.len() != sys.n {
                return Err(format!("rows {rows:?} of a map of {ny} rows"));
            }
            Ok(map_rows(&sys, slice, nx, ny, rows[0]..rows[1]))
        }
        Request::Conditions { scenario, grid } => {
            let sys = System::new(scenario).map_err(|e| e.to_string())?;
            let report = analysis::check_conditions(&sys, *grid);
            serde_json::to_vec(&report).map_err(|e| e.to_string())
        }
        Request::Synthesis { scenario, options } => {
            let out = synthesize(scenario, options).map_err(|e| e.to_string());
            serde_json::to_vec(&out).map_err(|e| e.to_string())
        }
    }
}

/// [`serve`] for a request as JSON (the worker's entry point).
pub fn serve_json(request: &str) -> Result<Vec<u8>, String> {
    let request: Request = serde_json::from_str(request).map_err(|e| e.to_string())?;
    serve(&request)
}

/// The maps a [`Request::MapRows`] asks for, as the bytes of its answer: the band of each
/// map in turn (open, plus, minus, then a typed H), rows in order.
fn map_rows(
    sys: &System,
    slice: &Slice,
    nx: usize,
    ny: usize,
    rows: std::ops::Range<usize>,
) -> Vec<u8> {
    let len = rows.len() * nx;
    let mut out = Vec::with_capacity(len * 8 * 4);
    let mut band = vec![0.0; len];
    for l in [Loop::Open, Loop::Plus, Loop::Minus] {
        let mut scratch = sys.jacobian_program(l).scratch();
        for (k, row) in band.chunks_mut(nx.max(1)).enumerate() {
            analysis::mu_row(sys, l, slice, nx, ny, rows.start + k, &mut scratch, row);
        }
        out.extend(band.iter().flat_map(|v| v.to_le_bytes()));
    }
    if !sys.auto_switching() {
        for (k, row) in band.chunks_mut(nx.max(1)).enumerate() {
            analysis::h_row(sys, slice, nx, ny, rows.start + k, row);
        }
        out.extend(band.iter().flat_map(|v| v.to_le_bytes()));
    }
    out
}

/// f64s from little-endian bytes; None when the length is not `count` values.
pub fn f64s(bytes: &[u8], count: usize) -> Option<Vec<f64>> {
    (bytes.len() == count * 8).then(|| {
        bytes
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("chunks of 8")))
            .collect()
    })
}

/// The conditions report in a worker's answer.
pub fn conditions_report(bytes: &[u8]) -> Result<ConditionsReport, RemoteError> {
    serde_json::from_slice(bytes).map_err(|e| RemoteError::Malformed(e.to_string()))
}

/// `ny` rows split into up to `parts` bands of about equal size.
pub fn bands(ny: usize, parts: usize) -> Vec<[usize; 2]> {
    let parts = parts.clamp(1, ny.max(1));
    (0..parts)
        .map(|p| [p * ny / parts, (p + 1) * ny / parts])
        .filter(|[a, b]| b > a)
        .collect()
}
