//! `simulate`: trajectories (Filippov or regularised) from `--x0`/`--y0` or the scenario's
//! pairs, as JSON (with the pairs' distance against the bound) or as CSV.

use clap::Args;

use crate::core::model::system::System;
use crate::core::sim::{self, Method, SimOptions, TerminationKind, Trajectory};

use super::args::{Format, ModeArg, Overrides, PairArgs, ScenarioArgs};
use super::output::{
    Nominal, NominalParams, PairJson, SimulateJson, TrajectoryJson, nominal_note, outln, print_json,
};
use super::{CliError, Exit};

/// Arguments of `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    pair: PairArgs,
    /// Output spacing (s).
    #[arg(long)]
    dt: Option<f64>,
    /// Relative tolerance.
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance.
    #[arg(long)]
    atol: Option<f64>,
    /// Simulate the open loop (u = 0) instead.
    #[arg(long = "open-loop")]
    open_loop: bool,
    /// Filippov or regularised.
    #[arg(long, value_enum, default_value_t = ModeArg::Filippov)]
    mode: ModeArg,
    /// Boundary-layer half width for the regularised mode.
    #[arg(long, default_value_t = 1e-3)]
    eps: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Json)]
    format: Format,
}

impl SimulateArgs {
    /// Simulates; exit 3 when a trajectory did not complete.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sys = self.scenario.system(&Overrides::default())?;
        let cfg = SimConfig::new(&sys, self)?;
        if self.format == Format::Csv && !(cfg.single && cfg.runs[0].1.is_none()) {
            return Err(CliError::Arg(
                "--format csv needs --x0 only (one trajectory)".into(),
            ));
        }
        let runs: Vec<Run> = cfg
            .runs
            .iter()
            .map(|r| Run::simulate(&sys, &cfg, r))
            .collect();
        match self.format {
            Format::Csv => print_csv(&sys, &runs[0].x)?,
            _ => print_runs(&sys, &runs)?,
        }
        let complete = runs.iter().all(Run::completed);
        Ok(if complete {
            Exit::Success
        } else {
            Exit::Incomplete
        })
    }
}

/// A validated simulate request.
pub struct SimConfig {
    /// Initial states to simulate (one or two; or the scenario's pairs) with their final time.
    pub runs: Vec<Start>,
    /// Options (t_end is set per run).
    pub opts: SimOptions,
    /// Whether --x0 was given (CSV allowed).
    pub single: bool,
}

/// Fails unless an optional value is positive and finite.
fn positive(v: Option<f64>, what: &str) -> Result<(), CliError> {
    match v {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(CliError::Arg(format!(
            "{what} must be positive and finite, got {v}"
        ))),
        _ => Ok(()),
    }
}

impl SimConfig {
    /// Validates the simulate arguments against the scenario.
    pub fn new(sys: &System, a: &SimulateArgs) -> Result<Self, CliError> {
        let sc = &sys.scenario;
        positive(a.pair.t_end, "--t-end")?;
        positive(a.dt, "--dt")?;
        positive(a.rtol, "--rtol")?;
        positive(a.atol, "--atol")?;
        if !(a.eps.is_finite() && a.eps > 0.0) {
            return Err(CliError::Arg(format!(
                "--eps must be positive, got {}",
                a.eps
            )));
        }
        let method = match (a.open_loop, a.mode) {
            (true, _) => Method::OpenLoop,
            (false, ModeArg::Filippov) => Method::Filippov,
            (false, ModeArg::Regularized) => Method::Regularized { eps: a.eps },
        };
        let runs = Self::starts(sys, &a.pair)?;
        let dt = a.dt.unwrap_or(sc.simulation.dt);
        if let Some(samples) = runs.iter().map(|r| r.2 / dt).find(|s| *s > 5.0e6) {
            return Err(CliError::Arg(format!(
                "t_end / dt = {samples} samples is too many (at most 5e6)"
            )));
        }
        Ok(Self {
            single: runs.len() == 1,
            runs,
            opts: SimOptions {
                dt,
                rtol: a.rtol.unwrap_or(sc.simulation.rtol),
                atol: a.atol.unwrap_or(sc.simulation.atol),
                method,
                ..SimOptions::default()
            },
        })
    }

    /// The starts: `--x0` (and `--y0`), or else every pair of the scenario.
    fn starts(sys: &System, pair: &PairArgs) -> Result<Vec<Start>, CliError> {
        let sc = &sys.scenario;
        if pair.x0.is_none() {
            if pair.y0.is_some() {
                return Err(CliError::Arg("--y0 needs --x0".into()));
            }
            if sc.pairs.is_empty() {
                return Err(CliError::Arg(
                    "the scenario has no [[pairs]]; give --x0 (and --y0)".into(),
                ));
            }
            return Ok(sc
                .pairs
                .iter()
                .map(|p| {
                    (
                        p.x0.clone(),
                        Some(p.y0.clone()),
                        pair.t_end.unwrap_or(p.t_end),
                    )
                })
                .collect());
        }
        let (x0, y0) = pair.starts(sys.n)?;
        let t_end = pair
            .t_end
            .unwrap_or_else(|| sc.pairs.first().map_or(5.0, |p| p.t_end));
        Ok(x0.map(|x| (x, y0, t_end)).into_iter().collect())
    }
}

/// A start: x₀, y₀ when there is a pair, the final time.
pub type Start = (Vec<f64>, Option<Vec<f64>>, f64);

/// One start simulated: x, y when given, and the continuous law's effort from x.
struct Run {
    x: Trajectory,
    y: Option<Trajectory>,
    effort_continuous: Option<f64>,
}

impl Run {
    fn simulate(sys: &System, cfg: &SimConfig, (x0, y0, t_end): &Start) -> Self {
        let opts = SimOptions {
            t_end: *t_end,
            ..cfg.opts.clone()
        };
        let continuous = SimOptions {
            method: Method::Continuous,
            ..opts.clone()
        };
        Self {
            x: sim::simulate(sys, x0, &opts),
            y: y0.as_ref().map(|y| sim::simulate(sys, y, &opts)),
            effort_continuous: sys
                .has_continuous_law()
                .then(|| sim::simulate(sys, x0, &continuous).effort),
        }
    }

    fn completed(&self) -> bool {
        std::iter::once(&self.x)
            .chain(&self.y)
            .all(|t| t.termination.kind == TerminationKind::Completed)
    }
}

/// `t,x1,…` a row per sample; an early end is said on stderr.
fn print_csv(sys: &System, t: &Trajectory) -> Result<(), CliError> {
    if let Some(n) = nominal_note(sys) {
        eprintln!("contraction-lab: simulated {n}");
    }
    outln!("t,{}", sys.scenario.states.join(","))?;
    for (ti, s) in t.t.iter().zip(&t.states) {
        let row: Vec<String> = s.iter().map(|v| format!("{v:.17e}")).collect();
        outln!("{ti},{}", row.join(","))?;
    }
    if t.termination.kind != TerminationKind::Completed {
        eprintln!(
            "contraction-lab: trajectory ended early: {}",
            t.termination.message
        );
    }
    Ok(())
}

/// The trajectories and the pairs' distances as JSON.
fn print_runs(sys: &System, runs: &[Run]) -> Result<(), CliError> {
    let pairs: Vec<PairJson> = runs
        .iter()
        .filter_map(|r| {
            let y = r.y.as_ref()?;
            let (distance, bound) = sim::distance_and_bound(&r.x, y, &sys.norm, sys.c_bar());
            Some(PairJson { distance, bound })
        })
        .collect();
    let trajectories = runs
        .iter()
        .flat_map(|r| {
            let x = TrajectoryJson {
                trajectory: &r.x,
                effort_continuous: r.effort_continuous,
            };
            let y = r.y.as_ref().map(|y| TrajectoryJson {
                trajectory: y,
                effort_continuous: None,
            });
            std::iter::once(x).chain(y)
        })
        .collect();
    print_json(&Nominal {
        result: &SimulateJson {
            trajectories,
            distance: pairs.first().map(|p| &p.distance),
            bound: pairs.first().map(|p| &p.bound),
            pairs: (pairs.len() > 1).then_some(pairs.as_slice()),
        },
        nominal: NominalParams::of(sys),
    })?;
    Ok(())
}
