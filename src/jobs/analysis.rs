//! The analysis of the system on screen over a window, as a job ([`AnalysisJob`]) in
//! stages: the μ maps (and a typed H) row by row, then H, Σ and its classes, the nullclines
//! row by row, the equilibria ([`crate::core::analysis`] does the mathematics). Natively on
//! a worker thread; on the web the whole job is one worker's request, answered as bytes
//! ([`encode_analysis`], [`decode_analysis`]).

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::request::{Remote, RemoteError, Request};
use super::resumable::{Resumable, within_budget};
use super::wire::{frame, unframe};
use crate::core::analysis::{
    self, Equilibrium, Grid, NullclineLines, Nullclines, SigmaKind, Slice, classify_sigma,
    equilibria, h_grid,
};
use crate::core::model::system::{Loop, System};
use rayon::prelude::*;

/// Everything the plane views draw that is expensive to compute (the conditions over the
/// whole C_d are a job of their own, [`ConditionsJob`](super::conditions::ConditionsJob): they do not change with the window).
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The system every field below was computed for: views draw from it, never from a
    /// newer system whose analysis is still running.
    pub system: Arc<System>,
    /// Window and slice.
    pub slice: Slice,
    /// μ(∂f/∂x).
    pub mu_open: Grid,
    /// μ(∂F+/∂x).
    pub mu_plus: Grid,
    /// μ(∂F-/∂x).
    pub mu_minus: Grid,
    /// H over the window.
    pub h: Grid,
    /// Σ polylines.
    pub sigma: Vec<Vec<[f64; 2]>>,
    /// Σ vertices classified by the signs of σ± = ∇H·F±.
    pub sigma_kind: Vec<Vec<SigmaKind>>,
    /// Zero sets of the two plotted closed-loop field components.
    pub nullclines: NullclineLines,
    /// Equilibria of the closed loop in the slice, with Jacobian eigenvalues (re, im).
    pub equilibria: Vec<Equilibrium>,
    /// Fraction of the window in S+.
    pub fraction_s_plus: f64,
    /// Compute time of the maps (s); for a worker's answer, from the request to the answer.
    pub map_secs: f64,
    /// For a worker's answer: the worker's own time for the whole analysis (s).
    pub worker_secs: Option<f64>,
    /// For a worker's answer: the time this thread took to decode it (s).
    pub decode_secs: f64,
}

/// The analysis of a window as a job in stages, each resumable or a few milliseconds
/// long: the μ maps (and a typed H) row by row, then Σ and its classes, the nullclines row
/// by row, the equilibria.
pub struct AnalysisJob {
    sys: Arc<System>,
    slice: Slice,
    nx: usize,
    ny: usize,
    row: usize,
    open: Vec<f64>,
    plus: Vec<f64>,
    minus: Vec<f64>,
    /// A typed H, row by row (the automatic H is μ + c̄ of the open loop).
    h: Vec<f64>,
    plane: Option<Plane>,
    nullclines: Option<Nullclines>,
    equilibria: Option<Vec<Equilibrium>>,
    map_secs: f64,
    /// When the job was sent to a worker, and the worker's analysis.
    sent: Option<web_time::Instant>,
    answered: Option<Analysis>,
}

/// What H gives over a window: Σ and its classes, the S⁺ fraction (of the finished maps,
/// or of the cached μ map re-thresholded for a new c̄).
pub struct Plane {
    /// H over the window.
    pub h: Grid,
    /// Σ polylines.
    pub sigma: Vec<Vec<[f64; 2]>>,
    /// Σ vertices classified by the signs of σ± = ∇H·F±.
    pub sigma_kind: Vec<Vec<SigmaKind>>,
    /// Fraction of the window in S+.
    pub fraction_s_plus: f64,
}

impl Plane {
    /// Σ, its classes and the S⁺ fraction of `sys`'s H over `slice`.
    pub fn of(sys: &System, slice: &Slice, h: Grid) -> Self {
        let sigma = analysis::sigma_polylines(&h);
        let sigma_kind = classify_sigma(sys, slice, &sigma);
        let fraction_s_plus = analysis::fractions(&h).s_plus;
        Self {
            h,
            sigma,
            sigma_kind,
            fraction_s_plus,
        }
    }
}

/// Rows per step: a frame's share on the web's single thread; all of them on a worker
/// thread, whose slices are long (a whole 512² map takes ~13 ms on two cores).
fn rows_per_step(budget_secs: f64) -> usize {
    if budget_secs >= 0.02 { usize::MAX } else { 4 }
}

impl AnalysisJob {
    /// A job for a system over a slice at nx×ny.
    pub fn new(sys: Arc<System>, slice: Slice, nx: usize, ny: usize) -> Self {
        let len = nx * ny;
        let h = if sys.auto_switching() {
            Vec::new()
        } else {
            vec![0.0; len]
        };
        Self {
            sys,
            slice,
            nx,
            ny,
            row: 0,
            open: vec![0.0; len],
            plus: vec![0.0; len],
            minus: vec![0.0; len],
            h,
            plane: None,
            nullclines: None,
            equilibria: None,
            map_secs: 0.0,
            sent: None,
            answered: None,
        }
    }

    /// Maps a block of rows (in parallel where there are cores).
    fn map_rows(&mut self, budget_secs: f64) {
        let start = web_time::Instant::now();
        let (nx, ny) = (self.nx, self.ny);
        let end = self.row.saturating_add(rows_per_step(budget_secs)).min(ny);
        let span = self.row * nx..end * nx;
        let (sys, slice, first) = (self.sys.as_ref(), &self.slice, self.row);
        let typed_h = !self.h.is_empty();
        let loops = [Loop::Open, Loop::Plus, Loop::Minus];
        let outs = [&mut self.open, &mut self.plus, &mut self.minus];
        for (l, out) in loops.into_iter().zip(outs) {
            out[span.clone()]
                .par_chunks_mut(nx.max(1))
                .enumerate()
                .for_each_init(
                    || sys.jacobian_program(l).scratch(),
                    |scratch, (k, row)| {
                        analysis::mu_row(sys, l, slice, nx, ny, first + k, scratch, row);
                    },
                );
        }
        if typed_h {
            self.h[span]
                .par_chunks_mut(nx.max(1))
                .enumerate()
                .for_each(|(k, row)| analysis::h_row(sys, slice, nx, ny, first + k, row));
        }
        self.row = end;
        self.map_secs += start.elapsed().as_secs_f64();
    }

    fn grid(&self, values: Vec<f64>) -> Grid {
        Grid {
            nx: self.nx,
            ny: self.ny,
            values,
            slice: self.slice.clone(),
        }
    }

    /// H, Σ and its classes from the finished maps.
    fn plane(&self) -> Plane {
        let sys = self.sys.as_ref();
        let h = if self.h.is_empty() {
            h_grid(sys, self.grid(self.open.clone()))
        } else {
            self.grid(self.h.clone())
        };
        Plane::of(sys, &self.slice, h)
    }

    /// One step of the next unfinished stage; true when all are done.
    fn step(&mut self, budget_secs: f64) -> bool {
        if self.row < self.ny {
            self.map_rows(budget_secs);
        } else if self.plane.is_none() {
            self.plane = Some(self.plane());
        } else if self.nullclines.as_ref().is_none_or(|n| !n.is_done()) {
            let (sys, slice) = (self.sys.as_ref(), &self.slice);
            let (nx, ny) = (self.nx, self.ny);
            self.nullclines
                .get_or_insert_with(|| Nullclines::new(nx, ny))
                .step(sys, slice, rows_per_step(budget_secs));
        } else if self.equilibria.is_none() {
            self.equilibria = Some(equilibria(&self.sys, &self.slice));
        }
        self.equilibria.is_some()
    }
}

impl AnalysisJob {
    /// Whether a worker's answer is in (so that it finishes without computing here).
    pub fn has_answer(&self) -> bool {
        self.answered.is_some()
    }
}

impl Resumable for AnalysisJob {
    type Output = Analysis;

    fn advance(&mut self, budget_secs: f64) -> bool {
        self.answered.is_some() || within_budget(budget_secs, || self.step(budget_secs))
    }

    fn progress(&self) -> Option<f32> {
        Some(self.row as f32 / (self.ny as f32 + 1.0))
    }

    fn finish(mut self) -> Analysis {
        if let Some(answered) = self.answered.take() {
            return answered;
        }
        while !self.advance(f64::INFINITY) {}
        let plane = self.plane.take().expect("advance made the plane");
        let nullclines = self
            .nullclines
            .take()
            .and_then(Nullclines::into_lines)
            .expect("advance traced the nullclines");
        let open = std::mem::take(&mut self.open);
        let plus = std::mem::take(&mut self.plus);
        let minus = std::mem::take(&mut self.minus);
        Analysis {
            system: Arc::clone(&self.sys),
            slice: self.slice.clone(),
            mu_open: self.grid(open),
            mu_plus: self.grid(plus),
            mu_minus: self.grid(minus),
            h: plane.h,
            sigma: plane.sigma,
            sigma_kind: plane.sigma_kind,
            nullclines,
            equilibria: self.equilibria.take().unwrap_or_default(),
            fraction_s_plus: plane.fraction_s_plus,
            map_secs: self.map_secs,
            worker_secs: None,
            decode_secs: 0.0,
        }
    }
}

/// The whole analysis on one worker (the conditions go to another): a job in frames
/// would get a few milliseconds of each frame, a worker has a core.
impl Remote for AnalysisJob {
    fn request(&mut self) -> Option<Request> {
        if self.row > 0 {
            return None;
        }
        self.sent = Some(web_time::Instant::now());
        Some(Request::Analysis {
            scenario: self.sys.scenario.clone(),
            slice: self.slice.clone(),
            nx: self.nx,
            ny: self.ny,
        })
    }

    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError> {
        let decoding = web_time::Instant::now();
        let mut answered = decode_analysis(reply, &self.sys, &self.slice, self.nx, self.ny)?;
        answered.decode_secs = decoding.elapsed().as_secs_f64();
        // What the user waited for: from the request to the answer.
        answered.map_secs = self
            .sent
            .map_or(answered.map_secs, |t| t.elapsed().as_secs_f64());
        self.answered = Some(answered);
        Ok(())
    }
}

/// What of an [`Analysis`] is not a map, as JSON beside the maps' bytes.
#[derive(Serialize, Deserialize)]
struct Curves {
    sigma: Vec<Vec<[f64; 2]>>,
    sigma_kind: Vec<Vec<SigmaKind>>,
    nullclines: NullclineLines,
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
