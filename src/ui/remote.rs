//! Work another instance of this program does for the UI: the web build's workers (Web
//! Workers running the same wasm). A [`Request`] names a part of a job by plain data,
//! [`serve`] computes it in the worker and answers with bytes, and the job takes the answer
//! in ([`Remote::absorb`]): the analysis of a window, the conditions over C_d, the worst
//! over the hidden states, the certificate, the synthesis and the metric search. Natively
//! the same functions run in the tests (a platform that serves requests in-process), so the
//! protocol is checked without a browser.
//!
//! Maps travel as little-endian f64s (a typed array on the web, transferred, not copied),
//! curves and reports as JSON (floats round-trip exactly).

use serde::{Deserialize, Serialize};

use std::sync::Arc;

use super::background::Job;
use super::compute::{Analysis, AnalysisJob};
use crate::core::analysis::{self, ConditionsReport, Grid, Slice};
use crate::core::analysis::{Equilibrium, SigmaKind};
use crate::core::design::metric::search_metric;
use crate::core::design::synthesis::{SynthesisOptions, synthesize};
use crate::core::model::scenario::Scenario;
use crate::core::model::system::System;
use crate::core::verify::certify::{CertifyOptions, certify};

/// A part of a job for a worker.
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
        Request::Analysis {
            scenario,
            slice,
            nx,
            ny,
        } => {
            let started = web_time::Instant::now();
            let sys = window_system(scenario, slice)?;
            let mut job = AnalysisJob::new(sys, slice.clone(), *nx, *ny);
            while !job.advance(f64::INFINITY) {}
            let mut analysis = job.finish();
            analysis.worker_secs = Some(started.elapsed().as_secs_f64());
            Ok(encode_analysis(&analysis))
        }
        Request::Conditions { scenario, grid } => {
            let sys = System::new(scenario).map_err(|e| e.to_string())?;
            let report = analysis::check_conditions(&sys, *grid);
            serde_json::to_vec(&report).map_err(|e| e.to_string())
        }
        Request::Projection {
            scenario,
            slice,
            nx,
            ny,
        } => {
            let sys = window_system(scenario, slice)?;
            let job = super::projection::ProjectionJob::new(sys, slice.clone(), *nx, *ny);
            Ok(super::projection::encode(&job.finish()))
        }
        Request::Certify { scenario, options } => {
            let sys = System::new(scenario).map_err(|e| e.to_string())?;
            let out = certify(&sys, options).map_err(|e| e.to_string());
            serde_json::to_vec(&out).map_err(|e| e.to_string())
        }
        Request::Metric { scenario, grid } => {
            let out = search_metric(scenario, *grid).map_err(|e| e.to_string());
            serde_json::to_vec(&out).map_err(|e| e.to_string())
        }
        Request::Synthesis { scenario, options } => {
            let out = synthesize(scenario, options).map_err(|e| e.to_string());
            serde_json::to_vec(&out).map_err(|e| e.to_string())
        }
    }
}

/// The system of a request for a window, which must be a window of its states.
fn window_system(scenario: &Scenario, slice: &Slice) -> Result<Arc<System>, String> {
    let sys = System::new(scenario).map_err(|e| e.to_string())?;
    if slice.base.len() != sys.n || slice.ax >= sys.n || slice.ay >= sys.n {
        return Err(format!(
            "a window of {} states for {} states",
            slice.base.len(),
            sys.n
        ));
    }
    Ok(Arc::new(sys))
}

/// [`serve`] for a request as JSON (the worker's entry point).
pub fn serve_json(request: &str) -> Result<Vec<u8>, String> {
    let request: Request = serde_json::from_str(request).map_err(|e| e.to_string())?;
    serve(&request)
}

/// What of an [`Analysis`] is not a map, as JSON beside the maps' bytes.
#[derive(Serialize, Deserialize)]
struct Curves {
    sigma: Vec<Vec<[f64; 2]>>,
    sigma_kind: Vec<Vec<SigmaKind>>,
    nullclines: [Vec<Vec<[f64; 2]>>; 2],
    equilibria: Vec<Equilibrium>,
    fraction_s_plus: f64,
    map_secs: f64,
    #[serde(default)]
    worker_secs: Option<f64>,
}

/// An analysis as bytes: the JSON of its curves (length first, u64 LE), then the four maps
/// (open, plus, minus, H) as f64 LE.
pub fn encode_analysis(a: &Analysis) -> Vec<u8> {
    let curves = Curves {
        sigma: a.sigma.clone(),
        sigma_kind: a.sigma_kind.clone(),
        nullclines: a.nullclines.clone(),
        equilibria: a.equilibria.clone(),
        fraction_s_plus: a.fraction_s_plus,
        map_secs: a.map_secs,
        worker_secs: a.worker_secs,
    };
    let maps = [&a.mu_open, &a.mu_plus, &a.mu_minus, &a.h].map(|g| g.values.as_slice());
    frame(&curves, &maps)
}

/// An answer's bytes: the head as JSON (its length first, u64 LE), then each map's values
/// as f64 LE.
pub fn frame<H: Serialize>(head: &H, maps: &[&[f64]]) -> Vec<u8> {
    let json = serde_json::to_vec(head).unwrap_or_default();
    let values: usize = maps.iter().map(|m| m.len()).sum();
    let mut out = Vec::with_capacity(8 + json.len() + 8 * values);
    out.extend((json.len() as u64).to_le_bytes());
    out.extend(json);
    for m in maps {
        out.extend(m.iter().flat_map(|v| v.to_le_bytes()));
    }
    out
}

/// The head and the `count` maps of `len` values each of an answer [`frame`] wrote (each map
/// read `per_call` values per call, which V8 optimises sooner than one loop over a whole map);
/// an answer of another shape is malformed.
pub fn unframe<H: serde::de::DeserializeOwned>(
    bytes: &[u8],
    count: usize,
    len: usize,
    per_call: usize,
) -> Result<(H, Vec<Vec<f64>>), RemoteError> {
    let malformed = |what: &str| RemoteError::Malformed(what.to_string());
    let (head_len, rest) = bytes
        .split_at_checked(8)
        .ok_or_else(|| malformed("no header"))?;
    let head_len = u64::from_le_bytes(head_len.try_into().expect("8 bytes")) as usize;
    let (json, maps) = rest
        .split_at_checked(head_len)
        .ok_or_else(|| malformed("a short head"))?;
    let head = serde_json::from_slice(json).map_err(|e| RemoteError::Malformed(e.to_string()))?;
    if maps.len() != count * len * 8 {
        return Err(malformed("the maps have the wrong size"));
    }
    let maps = maps
        .chunks_exact((len * 8).max(1))
        .map(|b| f64s(b, per_call))
        .collect::<Vec<_>>();
    if maps.len() != count {
        return Err(malformed("a map is missing"));
    }
    Ok((head, maps))
}

/// The analysis in a worker's answer, for the system and window it was asked for.
pub fn decode_analysis(
    bytes: &[u8],
    sys: &Arc<System>,
    slice: &Slice,
    nx: usize,
    ny: usize,
) -> Result<Analysis, RemoteError> {
    let (curves, maps): (Curves, _) = unframe(bytes, 4, nx * ny, nx)?;
    let mut grids = maps.into_iter().map(|values| Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    });
    let mut grid = || {
        grids
            .next()
            .ok_or_else(|| RemoteError::Malformed("a map is missing".into()))
    };
    Ok(Analysis {
        system: Arc::clone(sys),
        slice: slice.clone(),
        mu_open: grid()?,
        mu_plus: grid()?,
        mu_minus: grid()?,
        h: grid()?,
        sigma: curves.sigma,
        sigma_kind: curves.sigma_kind,
        nullclines: curves.nullclines,
        equilibria: curves.equilibria,
        fraction_s_plus: curves.fraction_s_plus,
        map_secs: curves.map_secs,
        worker_secs: curves.worker_secs,
        decode_secs: 0.0,
    })
}

/// f64s from little-endian bytes (a whole number of them), read `per_call` at a time:
/// V8 optimises a wasm function once it has been called often, so one call per row is
/// several times faster in the browser than one loop over a whole map.
fn f64s(bytes: &[u8], per_call: usize) -> Vec<f64> {
    #[inline(never)]
    fn read(bytes: &[u8], out: &mut Vec<f64>) {
        out.extend(
            bytes
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("chunks of 8"))),
        );
    }
    let mut out = Vec::with_capacity(bytes.len() / 8);
    for chunk in bytes.chunks((per_call * 8).max(8)) {
        read(chunk, &mut out);
    }
    out
}

/// The conditions report in a worker's answer.
pub fn conditions_report(bytes: &[u8]) -> Result<ConditionsReport, RemoteError> {
    serde_json::from_slice(bytes).map_err(|e| RemoteError::Malformed(e.to_string()))
}
