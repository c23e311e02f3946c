//! Where a worker's request is answered: [`serve_json`] is what the web build's worker runs
//! (`worker_serve` in the host), [`serve`] the same for a [`Request`] already parsed. Each
//! job is computed whole, with the code this thread runs in slices, and answered as bytes
//! (the job's own encoding, see [`wire`](super::wire)).

use std::sync::Arc;

use super::analysis::{AnalysisJob, encode_analysis};
use super::projection::{self, ProjectionJob};
use super::request::Request;
use super::resumable::Resumable;
use crate::core::analysis::{self, Slice};
use crate::core::design::metric::search_metric;
use crate::core::design::synthesis::synthesize;
use crate::core::model::scenario::Scenario;
use crate::core::model::system::System;
use crate::core::verify::certify::certify;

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
            let job = ProjectionJob::new(sys, slice.clone(), *nx, *ny);
            Ok(projection::encode(&job.finish()))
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
        Request::Sweep {
            scenario,
            spec,
            shard,
        } => {
            let out = super::sweep::decide_cells(scenario, spec, *shard).map_err(|e| e.to_string());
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
