//! The parameter plane: two parameters (or one and c̄) divided into N×N cells, and for each
//! cell the three conditions proved or refuted over C_d × the cell (the other uncertain
//! parameters over their own ranges), with the largest rate proved there.
//!
//! Per cell (i along x, j along y, from the low ends):
//! - the *verdict* is the certificate's on C_d × cell at c = c̄ − δ (the scenario's c̄ and
//!   controller): "certified" holds for every parameter value in the cell; a
//!   counterexample names its state and parameter values;
//! - the *rate* is a proved lower bound of the contraction rate on C_d × cell:
//!   −max of the proved upper bounds of μ(∂F±/∂x) on S̄± with Σ regular and condition 3
//!   proved (the best-first branch-and-bound of [`super::robust::rate_under_error`] at
//!   η = 0), raised to c̄ − δ where the cell is certified; None where nothing positive is
//!   proved. Its tolerance is stated per cell: `rate_gap` = (the smallest −μ sampled on
//!   S̄± over the cell) − rate, an upper bound of how far the true rate can be above it.
//!
//! With `c_bar` as the y axis, the controller keeps the scenario's c̄ (the automatic H
//! too) and row j asks for the rates in [c̄_j, c̄_{j+1}]: "certified" when the rate proved
//! on the x cell is ≥ c̄_{j+1} (every rate in the row holds), "counterexample" when a
//! counterexample to the rate c̄_j − δ is proved (no rate in the row holds everywhere),
//! "undecided" otherwise; the rate is the x cell's.
//!
//! Every cell is decided by box counts, not by the clock, so a cell's result is the same
//! on one thread, on many, in a shard or in the web build.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::core::expr::interval::Interval;
use crate::core::model::param::Param;
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::{Loop, System};
use crate::core::verify::certify::{
    Certifier, CertifyOptions, Counterexample, Quantities, Verdict,
};
use crate::core::verify::error::CertifyError;
use crate::core::verify::robust::{MarginQuantities, RobustError};

/// The name of the c̄ axis.
pub const C_BAR: &str = "c_bar";

/// Errors setting up a sweep.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// An axis that is not a parameter of the scenario (or c_bar for y).
    #[error("axis `{name}`: {why}")]
    Axis {
        /// The name given.
        name: String,
        /// What is wrong.
        why: String,
    },
    /// A range that is empty, reversed or not finite.
    #[error("{axis} range [{lo}, {hi}]: need finite lo < hi")]
    Range {
        /// Which axis.
        axis: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
    },
    /// Cells out of 1..=1024.
    #[error("--cells {0}: use 1 to 1024")]
    Cells(usize),
    /// The swept scenario does not compile.
    #[error("the swept scenario")]
    Scenario(#[from] ScenarioError),
    /// The certificate cannot be set up.
    #[error("the cells' certificate")]
    Certify(#[from] CertifyError),
    /// The rate bound cannot be set up.
    #[error("the cells' rate bound")]
    Robust(#[from] RobustError),
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// The x axis: a parameter's name.
    pub x: String,
    /// The y axis: a parameter's name or `c_bar`.
    pub y: String,
    /// The x range (default: the parameter's range in the scenario).
    pub x_range: Option<[f64; 2]>,
    /// The y range (default: the parameter's range; for c_bar, [0, 2 c̄]).
    pub y_range: Option<[f64; 2]>,
    /// Cells per axis.
    pub cells: usize,
    /// Each cell's certificate (its time limit is a safety net: budgets are box counts).
    pub certify: CertifyOptions,
    /// Boxes of each cell's rate bound.
    pub rate_boxes: usize,
}

impl SweepSpec {
    /// A spec with the default budgets.
    pub fn new(x: &str, y: &str, cells: usize) -> Self {
        Self {
            x: x.into(),
            y: y.into(),
            x_range: None,
            y_range: None,
            cells,
            certify: CertifyOptions {
                max_boxes: 4000,
                max_depth: 24,
                time_limit_secs: 600.0,
                ..Default::default()
            },
            rate_boxes: 400,
        }
    }
}

/// One decided cell.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepCell {
    /// Column (along x, from the low end).
    pub i: usize,
    /// Row (along y, from the low end).
    pub j: usize,
    /// Proved, refuted or neither over C_d × the cell.
    pub verdict: Verdict,
    /// The proved rate (None: nothing positive proved).
    pub rate: Option<f64>,
    /// How far the true rate may be above `rate` (sampled; None without a rate).
    pub rate_gap: Option<f64>,
    /// The counterexample, with its parameter values.
    pub counterexample: Option<Counterexample>,
}

/// The finished (or partly finished) plane, as `sweep --format json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResult {
    /// The x axis.
    pub x: String,
    /// The y axis.
    pub y: String,
    /// The x range.
    pub x_range: [f64; 2],
    /// The y range.
    pub y_range: [f64; 2],
    /// Cells per axis.
    pub cells: usize,
    /// `verdict[j][i]` (None: not decided, e.g. outside a shard).
    pub verdict: Vec<Vec<Option<Verdict>>>,
    /// `rate[j][i]`.
    pub rate: Vec<Vec<Option<f64>>>,
    /// `rate_gap[j][i]`: the stated tolerance of each rate.
    pub rate_gap: Vec<Vec<Option<f64>>>,
    /// How the rate is obtained and what it is to the true one.
    pub rate_tolerance: String,
    /// What every verdict rests on.
    pub rests_on: Vec<String>,
}

/// A resumable sweep: decide cells one by one ([`Sweep::advance`]) or all at once on
/// threads ([`Sweep::run`]); [`Sweep::result`] at any time.
pub struct Sweep {
    sys: System,
    spec: SweepSpec,
    x_range: [f64; 2],
    y_range: [f64; 2],
    /// Index among the uncertain parameters of x, and of y (None: c̄).
    x_param: usize,
    y_param: Option<usize>,
    q: Quantities,
    margin: MarginQuantities,
    /// Cells decided, by index j·N + i.
    decided: Vec<Option<SweepCell>>,
    /// The cells this sweep decides (all, or a shard's), in order, and the next one.
    todo: Vec<usize>,
    next: usize,
    /// With c̄ as y: the rate proved on each x cell (every row of a column shares it).
    column_rate: Vec<std::sync::OnceLock<f64>>,
}

/// A range given or the parameter's own.
fn axis_range(
    sc: &Scenario,
    name: &str,
    given: Option<[f64; 2]>,
    axis: &'static str,
) -> Result<[f64; 2], SweepError> {
    let r = match (given, sc.params.get(name)) {
        (Some(r), Some(_)) => r,
        (None, Some(p)) => p.range.ok_or_else(|| SweepError::Axis {
            name: name.into(),
            why: format!("the parameter has no range in the scenario: give --{axis}-range lo,hi"),
        })?,
        (_, None) => {
            let names: Vec<&str> = sc.params.keys().map(String::as_str).collect();
            return Err(SweepError::Axis {
                name: name.into(),
                why: format!(
                    "not a parameter of the scenario (its parameters: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                ),
            });
        }
    };
    check_range(r, axis)
}

fn check_range(r: [f64; 2], axis: &'static str) -> Result<[f64; 2], SweepError> {
    if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1] && (r[1] - r[0]).is_finite()) {
        return Err(SweepError::Range {
            axis,
            lo: r[0],
            hi: r[1],
        });
    }
    Ok(r)
}

/// Edge k of N cells over a range (edge N is the upper end exactly: no gaps).
pub fn edge(r: [f64; 2], k: usize, cells: usize) -> f64 {
    if k >= cells {
        r[1]
    } else {
        r[0] + (r[1] - r[0]) * k as f64 / cells as f64
    }
}

/// The scenario with the swept parameter uncertain over the hull of its range and value.
fn widened(sc: &mut Scenario, name: &str, r: [f64; 2]) {
    if let Some(p) = sc.params.get_mut(name) {
        let lo = r[0].min(p.value);
        let hi = r[1].max(p.value);
        *p = Param::uncertain(p.value, [lo, hi]);
    }
}

impl Sweep {
    /// Sets up the sweep of `spec` over the scenario.
    pub fn new(sc: &Scenario, spec: SweepSpec) -> Result<Self, SweepError> {
        if spec.cells == 0 || spec.cells > 1024 {
            return Err(SweepError::Cells(spec.cells));
        }
        let x_range = axis_range(sc, &spec.x, spec.x_range, "x")?;
        let y_is_c_bar = spec.y == C_BAR;
        if spec.x == C_BAR {
            return Err(SweepError::Axis {
                name: spec.x.clone(),
                why: "c_bar may be the y axis only (--y c_bar)".into(),
            });
        }
        if spec.x == spec.y {
            return Err(SweepError::Axis {
                name: spec.y.clone(),
                why: "x and y must be different".into(),
            });
        }
        let y_range = if y_is_c_bar {
            let c = sc.measure.c_bar;
            check_range(spec.y_range.unwrap_or([0.0, 2.0 * c.abs()]), "y")?
        } else {
            axis_range(sc, &spec.y, spec.y_range, "y")?
        };
        let mut swept = sc.clone();
        widened(&mut swept, &spec.x, x_range);
        if !y_is_c_bar {
            widened(&mut swept, &spec.y, y_range);
        }
        let sys = System::new(&swept)?;
        let index = |name: &str| {
            sys.uncertain_params()
                .iter()
                .position(|(k, _, _)| k == name)
                .unwrap_or(0)
        };
        let q = Quantities::new(&sys, spec.certify.delta)?;
        let margin = MarginQuantities::new(&sys)?;
        let total = spec.cells * spec.cells;
        Ok(Self {
            x_param: index(&spec.x),
            y_param: (!y_is_c_bar).then(|| index(&spec.y)),
            sys,
            x_range,
            y_range,
            q,
            margin,
            decided: vec![None; total],
            todo: (0..total).collect(),
            next: 0,
            column_rate: (0..spec.cells)
                .map(|_| std::sync::OnceLock::new())
                .collect(),
            spec,
        })
    }

    /// Restricts the sweep to shard `k` of `of` (1-based, `k ≤ of`): a contiguous run of
    /// cells in row-major order. Shards together decide every cell once.
    pub fn shard(&mut self, k: usize, of: usize) {
        let total = self.decided.len();
        let (k, of) = (k.clamp(1, of.max(1)), of.max(1));
        self.todo = ((k - 1) * total / of..k * total / of).collect();
        self.next = 0;
    }

    /// The compiled system the cells are judged on (the swept parameters uncertain).
    pub fn system(&self) -> &System {
        &self.sys
    }

    /// Cells per axis.
    pub fn cells(&self) -> usize {
        self.spec.cells
    }

    /// Whether every cell of this sweep (or shard) is decided.
    pub fn is_done(&self) -> bool {
        self.next >= self.todo.len()
    }

    /// Cells left to decide.
    pub fn remaining(&self) -> usize {
        self.todo.len() - self.next.min(self.todo.len())
    }

    /// Decides cells for about `budget_secs` of wall time (at least one when any is left;
    /// as many at once as there are threads) and returns them. The UI calls this once per
    /// frame or job slice and draws what comes back.
    pub fn advance(&mut self, budget_secs: f64) -> Vec<SweepCell> {
        let started = web_time::Instant::now();
        let chunk = rayon::current_num_threads().max(1);
        let mut out = Vec::new();
        while !self.is_done() {
            let end = (self.next + chunk).min(self.todo.len());
            let batch: Vec<usize> = self.todo[self.next..end].to_vec();
            let cells: Vec<SweepCell> = batch.par_iter().map(|&k| self.decide(k)).collect();
            self.next = end;
            for c in cells {
                self.decided[c.j * self.spec.cells + c.i] = Some(c.clone());
                out.push(c);
            }
            if started.elapsed().as_secs_f64() >= budget_secs {
                break;
            }
        }
        out
    }

    /// Decides every cell left, on all threads.
    pub fn run(&mut self) {
        let rest: Vec<usize> = self.todo[self.next.min(self.todo.len())..].to_vec();
        let cells: Vec<SweepCell> = rest.par_iter().map(|&k| self.decide(k)).collect();
        self.next = self.todo.len();
        for c in cells {
            let k = c.j * self.spec.cells + c.i;
            self.decided[k] = Some(c);
        }
    }

    /// The box C_d × P of cell index `k` (= j·N + i), one `[lo, hi]` per variable.
    pub fn cell_box(&self, k: usize) -> Vec<[f64; 2]> {
        let n = self.spec.cells;
        let (i, j) = (k % n, k / n);
        let mut b = self.sys.certify_box();
        let at = self.sys.n;
        b[at + self.x_param] = [edge(self.x_range, i, n), edge(self.x_range, i + 1, n)];
        if let Some(yp) = self.y_param {
            b[at + yp] = [edge(self.y_range, j, n), edge(self.y_range, j + 1, n)];
        }
        b
    }

    /// Decides cell `k` (pure: the same answer on any thread).
    pub fn decide(&self, k: usize) -> SweepCell {
        let n = self.spec.cells;
        let (i, j) = (k % n, k / n);
        let region = self.cell_box(k);
        let names = self.sys.variable_names();
        let root: Vec<Interval> = region.iter().map(|r| Interval::new(r[0], r[1])).collect();
        let certificate = |rate: f64| {
            let mut q = self.q.clone();
            q.set_rate(rate);
            let mut c = Certifier::with_quantities(
                q,
                &region,
                &names,
                Vec::new(),
                self.spec.certify.clone(),
            );
            while !c.step(4096) {}
            c.finish()
        };
        let delta = self.spec.certify.delta;
        let (bound, verdict, counterexample, certified_rate) = match self.y_param {
            Some(_) => {
                let c = certificate(self.sys.c_bar() - delta);
                // A certified rate is a floor: the search only looks above it.
                let at = (c.verdict == Verdict::Certified).then_some(c.rate);
                let floor = at.unwrap_or(f64::NEG_INFINITY);
                let bound = self
                    .margin
                    .rate_above(root, 0.0, self.spec.rate_boxes, floor);
                (bound, c.verdict, c.counterexample, at)
            }
            None => {
                // The box is the x cell's alone: every row of the column shares its rate.
                let bound = *self.column_rate[i]
                    .get_or_init(|| self.margin.rate_on(root, 0.0, self.spec.rate_boxes));
                let (lo, hi) = (edge(self.y_range, j, n), edge(self.y_range, j + 1, n));
                if bound >= hi {
                    (bound, Verdict::Certified, None, None)
                } else {
                    let c = certificate((lo - delta).max(f64::MIN_POSITIVE));
                    match c.verdict {
                        Verdict::Counterexample => {
                            (bound, Verdict::Counterexample, c.counterexample, None)
                        }
                        _ => (bound, Verdict::Undecided, None, None),
                    }
                }
            }
        };
        let proved = certified_rate.map_or(bound, |c| bound.max(c));
        let rate = (proved.is_finite() && proved > 0.0).then_some(proved);
        SweepCell {
            i,
            j,
            verdict,
            rate,
            rate_gap: rate.map(|r| (self.sampled_rate(&region) - r).max(0.0)),
            counterexample,
        }
    }

    /// The smallest −μ(∂F±/∂x) sampled on S̄± over a box of C_d × P (5 points per state
    /// axis, the parameters at the box's centre and corners): the true rate is at most this.
    fn sampled_rate(&self, region: &[[f64; 2]]) -> f64 {
        let sys = &self.sys;
        let n = sys.n;
        let mut ev = sys.evaluator();
        let per = 5usize;
        let params: Vec<Vec<f64>> = parameter_samples(&region[n..]);
        let mut worst = f64::NEG_INFINITY;
        let mut x = vec![0.0; n];
        for p in &params {
            ev.set_params(p);
            for idx in 0..per.pow(n as u32) {
                let mut rest = idx;
                for (xi, r) in x.iter_mut().zip(region) {
                    *xi = r[0] + (r[1] - r[0]) * (rest % per) as f64 / (per - 1) as f64;
                    rest /= per;
                }
                let h = ev.h_value(&x);
                for (on, l) in [(h >= 0.0, Loop::Plus), (h <= 0.0, Loop::Minus)] {
                    let mu = ev.mu(l, &x);
                    if on && mu.is_finite() {
                        worst = worst.max(mu);
                    }
                }
            }
        }
        -worst
    }

    /// The plane so far.
    pub fn result(&self) -> SweepResult {
        let n = self.spec.cells;
        let grid = |f: &dyn Fn(&SweepCell) -> Option<f64>| -> Vec<Vec<Option<f64>>> {
            (0..n)
                .map(|j| {
                    (0..n)
                        .map(|i| self.decided[j * n + i].as_ref().and_then(f))
                        .collect()
                })
                .collect()
        };
        let mut rests_on = vec![
            format!(
                "each cell: the certificate of conditions 1–3 over C_d × the cell at rate c̄ − δ = {} (interval branch-and-bound, ≤ {} boxes, depth ≤ {}): \"certified\" is a proof for every parameter value in the cell, \"counterexample\" a proved failure at the state and parameter values it names, \"undecided\" neither within the budget",
                self.sys.c_bar() - self.spec.certify.delta,
                self.spec.certify.max_boxes,
                self.spec.certify.max_depth
            ),
            "the plant (f, g) holds for every value in the cell; the controller (u±, H) uses the nominal values".into(),
        ];
        let others: Vec<String> = self
            .sys
            .uncertain_params()
            .iter()
            .filter(|(k, _, _)| *k != self.spec.x && *k != self.spec.y)
            .map(|(k, _, r)| format!("{k} in [{}, {}]", r[0], r[1]))
            .collect();
        if !others.is_empty() {
            rests_on.push(format!(
                "the other uncertain parameters over their ranges: {}",
                others.join(", ")
            ));
        }
        if self.y_param.is_none() {
            rests_on.push(format!(
                "y is the required rate c̄ (the controller keeps the scenario's c̄ = {}): row j is certified when the rate proved on the x cell is ≥ the row's upper c̄, a counterexample when the rate (row's lower c̄) − δ is refuted",
                self.sys.c_bar()
            ));
        }
        SweepResult {
            x: self.spec.x.clone(),
            y: self.spec.y.clone(),
            x_range: self.x_range,
            y_range: self.y_range,
            cells: n,
            verdict: (0..n)
                .map(|j| {
                    (0..n)
                        .map(|i| self.decided[j * n + i].as_ref().map(|c| c.verdict))
                        .collect()
                })
                .collect(),
            rate: grid(&|c| c.rate),
            rate_gap: grid(&|c| c.rate_gap),
            rate_tolerance: format!(
                "rate: a proved lower bound of the contraction rate on C_d × the cell (−max of interval upper bounds of μ(∂F±/∂x) on S̄± with Σ regular and condition 3 proved; best-first branch-and-bound, ≤ {} boxes; raised to c̄ − δ where the cell is certified); rate_gap: the smallest −μ sampled on S̄± over the cell minus the rate, so the true rate lies in [rate, rate + rate_gap]",
                self.spec.rate_boxes
            ),
            rests_on,
        }
    }
}

/// The parameters' sample points of a box: its centre and, for up to 3 axes, its corners
/// (more axes: the centre and the two extreme corners).
pub fn parameter_samples(p: &[[f64; 2]]) -> Vec<Vec<f64>> {
    let centre: Vec<f64> = p.iter().map(|r| 0.5 * (r[0] + r[1])).collect();
    let mut out = vec![centre];
    if p.is_empty() {
        return out;
    }
    if p.len() <= 3 {
        for mask in 0..(1usize << p.len()) {
            out.push(
                p.iter()
                    .enumerate()
                    .map(|(k, r)| r[(mask >> k) & 1])
                    .collect(),
            );
        }
    } else {
        out.push(p.iter().map(|r| r[0]).collect());
        out.push(p.iter().map(|r| r[1]).collect());
    }
    out
}

/// Joins shards of one sweep: each cell from the part that decided it. Parts must share
/// axes, ranges and cells.
pub fn merge(parts: &[SweepResult]) -> Result<SweepResult, String> {
    let first = parts.first().ok_or("no parts to merge")?;
    let mut out = first.clone();
    for p in &parts[1..] {
        if (&p.x, &p.y, p.x_range, p.y_range, p.cells)
            != (
                &first.x,
                &first.y,
                first.x_range,
                first.y_range,
                first.cells,
            )
        {
            return Err("the parts are not of one sweep (axes, ranges or cells differ)".into());
        }
        let n = first.cells;
        let shaped = |g: &Vec<Vec<Option<Verdict>>>| g.len() == n && g.iter().all(|r| r.len() == n);
        if !shaped(&p.verdict) || !shaped(&out.verdict) {
            return Err("a part's grid is not cells × cells".into());
        }
        for j in 0..n {
            for i in 0..n {
                if p.verdict[j][i].is_some() {
                    if out.verdict[j][i].is_some() {
                        return Err(format!("cell ({i}, {j}) is in two parts"));
                    }
                    out.verdict[j][i] = p.verdict[j][i];
                    out.rate[j][i] = p.rate[j][i];
                    out.rate_gap[j][i] = p.rate_gap[j][i];
                }
            }
        }
    }
    Ok(out)
}
