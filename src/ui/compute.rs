//! The background jobs ([`Job`]s for a [`Background`](super::background::Background)): the
//! analysis of the system on screen (μ maps row by row, then H, Σ, nullclines, equilibria
//! and the conditions) as [`AnalysisJob`], and the design assistant's — the certificate
//! ([`CertifyJob`]), the largest-box search ([`GrowJob`]), the synthesis and the metric
//! search ([`OneShot`]). Each runs on a worker thread natively (the certificate in slices
//! per frame, so that Stop keeps what it proved); on the web the analysis, the conditions,
//! the certificate, the synthesis and the metric search go to web workers ([`Remote`]) and
//! the box search runs in slices per frame, with the same code.

use std::sync::Arc;

use super::background::Job;
use super::remote::{self, Remote, RemoteError, Request};
use crate::core::design::metric::{MetricSearch, search_metric};
use crate::core::design::synthesis::{Synthesis, SynthesisOptions, synthesize};
use crate::core::model::scenario::Scenario;
use crate::core::verify::certify::{Certificate, Certifier, CertifyError, CertifyOptions};
use crate::core::verify::invariance::{BoxGrower, LargestBox};

use crate::core::analysis::{
    self, ConditionsCheck, ConditionsReport, Equilibrium, Grid, NullclineLines, Nullclines,
    SigmaKind, Slice, classify_sigma, equilibria, h_grid,
};
use crate::core::model::system::{Loop, System};
use rayon::prelude::*;

/// Everything the plane views draw that is expensive to compute (the conditions over the
/// whole C_d are a job of their own, [`ConditionsJob`]: they do not change with the window).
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

/// The three conditions of Theorem 3 over C_d, for the system they were checked for.
#[derive(Debug, Clone)]
pub struct Checked {
    /// The system checked.
    pub system: Arc<System>,
    /// The check's report.
    pub report: ConditionsReport,
}

/// What a plot's bounds are relative to: the plotted axes and C_d's ranges on them. When
/// it changes (new axes, a new scenario) the old bounds mean nothing and are reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlotFrame {
    axes: (usize, usize),
    ranges_bits: [[u64; 2]; 2],
}

impl PlotFrame {
    /// The frame of an analysis.
    pub fn of(an: &Analysis) -> Self {
        let range = |i: usize| an.system.scenario.range(i).map(f64::to_bits);
        Self {
            axes: (an.slice.ax, an.slice.ay),
            ranges_bits: [range(an.slice.ax), range(an.slice.ay)],
        }
    }

    /// Stores this frame as the one drawn; true when it differs from the previous one.
    pub fn replaces(self, drawn: &mut Option<Self>) -> bool {
        drawn.replace(self) != Some(self)
    }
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

/// What the finished maps give: H, Σ and its classes, the S⁺ fraction.
struct Plane {
    h: Grid,
    sigma: Vec<Vec<[f64; 2]>>,
    sigma_kind: Vec<Vec<SigmaKind>>,
    fraction_s_plus: f64,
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
        let sigma = analysis::sigma_polylines(&h);
        let sigma_kind = classify_sigma(sys, &self.slice, &sigma);
        let fraction_s_plus = analysis::fractions(&h).s_plus;
        Plane {
            h,
            sigma,
            sigma_kind,
            fraction_s_plus,
        }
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

impl Job for AnalysisJob {
    type Output = Analysis;

    fn advance(&mut self, budget_secs: f64) -> bool {
        if self.answered.is_some() {
            return true;
        }
        let start = web_time::Instant::now();
        loop {
            if self.step(budget_secs) {
                return true;
            }
            if start.elapsed().as_secs_f64() > budget_secs {
                return false;
            }
        }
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
    fn requests(&mut self, _workers: usize) -> Vec<Request> {
        if self.row > 0 {
            return Vec::new();
        }
        self.sent = Some(web_time::Instant::now());
        vec![Request::Analysis {
            scenario: self.sys.scenario.clone(),
            slice: self.slice.clone(),
            nx: self.nx,
            ny: self.ny,
        }]
    }

    fn absorb(&mut self, _part: usize, reply: &[u8]) -> Result<(), RemoteError> {
        let decoding = web_time::Instant::now();
        let mut answered =
            remote::decode_analysis(reply, &self.sys, &self.slice, self.nx, self.ny)?;
        answered.decode_secs = decoding.elapsed().as_secs_f64();
        // What the user waited for: from the request to the answer.
        answered.map_secs = self
            .sent
            .map_or(answered.map_secs, |t| t.elapsed().as_secs_f64());
        self.answered = Some(answered);
        Ok(())
    }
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

impl Job for ConditionsJob {
    type Output = Checked;

    fn advance(&mut self, budget_secs: f64) -> bool {
        if self.answered.is_some() {
            return true;
        }
        let start = web_time::Instant::now();
        let chunks = if budget_secs >= 0.02 {
            2 * rayon::current_num_threads()
        } else {
            1
        };
        loop {
            if self.check.advance(&self.sys, chunks) {
                return true;
            }
            if start.elapsed().as_secs_f64() > budget_secs {
                return false;
            }
        }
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
    fn requests(&mut self, _workers: usize) -> Vec<Request> {
        vec![Request::Conditions {
            scenario: self.sys.scenario.clone(),
            grid: self.grid,
        }]
    }

    fn absorb(&mut self, _part: usize, reply: &[u8]) -> Result<(), RemoteError> {
        self.answered = Some(remote::conditions_report(reply)?);
        Ok(())
    }
}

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

impl<T: Send + serde::de::DeserializeOwned + 'static> Job for OneShot<T> {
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
    fn requests(&mut self, _workers: usize) -> Vec<Request> {
        vec![self.request.clone()]
    }

    fn absorb(&mut self, _part: usize, reply: &[u8]) -> Result<(), RemoteError> {
        let out =
            serde_json::from_slice(reply).map_err(|e| RemoteError::Malformed(e.to_string()))?;
        self.out = Some(out);
        Ok(())
    }
}

/// The largest-box search as a [`Job`].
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

impl Job for GrowJob {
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

/// The certificate over C_d as a job: the certifier advances here in slices (and can be
/// stopped for what it proved so far), or the whole run goes to a web worker, which runs it
/// at full speed and answers with the certificate.
pub struct CertifyJob {
    certifier: Certifier,
    scenario: Scenario,
    options: CertifyOptions,
    answer: Option<Certificate>,
}

impl CertifyJob {
    /// The certificate of `sys` with `options`.
    pub fn new(sys: &System, options: CertifyOptions) -> Result<Self, CertifyError> {
        Ok(Self {
            certifier: Certifier::new(sys, options.clone())?,
            scenario: sys.scenario.clone(),
            options,
            answer: None,
        })
    }

    /// Boxes evaluated so far here (0 while a worker has the run).
    pub fn evaluated(&self) -> usize {
        self.certifier.evaluated()
    }
}

impl Job for CertifyJob {
    type Output = Certificate;

    fn advance(&mut self, budget_secs: f64) -> bool {
        self.answer.is_some() || self.certifier.step_for(budget_secs)
    }

    fn finish(self) -> Certificate {
        self.answer.unwrap_or_else(|| self.certifier.finish())
    }
}

impl Remote for CertifyJob {
    fn requests(&mut self, _workers: usize) -> Vec<Request> {
        vec![Request::Certify {
            scenario: self.scenario.clone(),
            options: self.options.clone(),
        }]
    }

    fn absorb(&mut self, _part: usize, reply: &[u8]) -> Result<(), RemoteError> {
        let out: Result<Certificate, String> =
            serde_json::from_slice(reply).map_err(|e| RemoteError::Malformed(e.to_string()))?;
        self.answer = Some(out.map_err(RemoteError::Worker)?);
        Ok(())
    }
}
