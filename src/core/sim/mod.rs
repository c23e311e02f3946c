//! The event-driven Filippov simulator (after Piiroinen & Kuznetsov, ACM TOMS 34(3), 2008).
//!
//! One smooth mode is integrated at a time with an embedded Runge–Kutta pair. H = 0 is
//! located by root finding on the dense output; at Σ the signs of σ± = ∇H·F± decide between
//! crossing, attractive sliding (integrated with the Filippov convex combination and
//! projected back onto Σ) and repulsive sliding (reported as `escaping`, since solutions are
//! not unique there). Sliding ends where σ⁺ or σ⁻ reaches 0. The regularised system f_ε of
//! Sotomayor–Teixeira is a second mode.
//!
//! - this file: [`Method`], [`SimOptions`], [`Trajectory`], [`Event`]/[`EventKind`],
//!   [`Termination`], [`Stats`], [`Mode`], [`simulate`] and [`transition`];
//! - [`stepper`] — the one Runge–Kutta stepper (stages, step-size factor, first same as
//!   last, Hairer's dense output) over a [`stepper::Tableau`];
//! - [`dopri5`], [`dop853`] — the two Dormand–Prince tableaus with their error estimators;
//! - `simulation` — the integration loop, a `Simulation` advanced one step at a time;
//! - `events` — the event functions of each mode, their location on the dense output and
//!   the mode σ± decide on Σ;
//! - `fields` — F±, the sliding combination, the regularised blend and the projection
//!   onto Σ at single points;
//! - `distance` — the distance between two trajectories and the bound of Theorem 1.
//!
//! Imports [`crate::core::expr`] and [`crate::core::model`] only (checked by the layering
//! test).

mod distance;
pub mod dop853;
pub mod dopri5;
mod events;
mod fields;
mod simulation;
pub mod stepper;

use serde::Serialize;

pub use distance::{Bound, Distance, distance_and_bound};
pub use stepper::Integrator;

use crate::core::model::system::System;
use simulation::Simulation;

/// How the closed loop is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Method {
    /// Event-driven Filippov solution.
    Filippov,
    /// The regularised system with boundary layer |H| < ε.
    Regularized {
        /// Half-width of the boundary layer.
        eps: f64,
    },
    /// The open loop f (u = 0).
    OpenLoop,
    /// f + g û with the scenario's continuous law.
    Continuous,
}

/// Integrator settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// Final time (s).
    pub t_end: f64,
    /// Output spacing (s); samples at k·dt and at t_end.
    pub dt: f64,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Integration method.
    pub method: Method,
    /// Maximum accepted + rejected steps.
    pub max_steps: usize,
    /// |x|∞ above which the solution is declared to blow up.
    pub blowup: f64,
    /// Maximum number of events in total before declaring chattering.
    pub max_events: usize,
    /// The Runge–Kutta pair.
    pub integrator: Integrator,
    /// Integrate backward in time: the solution of ẋ = −F(x) (Filippov's construction
    /// applied to the reversed fields, so attractive sliding becomes repulsive), reported
    /// at times −s for s in [0, t_end].
    pub backward: bool,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            t_end: 5.0,
            dt: 0.01,
            rtol: 1e-9,
            atol: 1e-12,
            method: Method::Filippov,
            max_steps: 200_000,
            blowup: 1e10,
            max_events: 2_000,
            integrator: Integrator::Dop853,
            backward: false,
        }
    }
}

/// Kind of discrete event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Transversal crossing of Σ.
    Crossing,
    /// Arrival on Σ with attractive sliding.
    SlidingStart,
    /// Departure from Σ at a tangency (σ⁺ or σ⁻ = 0).
    SlidingEnd,
}

/// A discrete event.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Time (s).
    pub t: f64,
    /// What happened.
    pub kind: EventKind,
    /// State at the event.
    pub state: Vec<f64>,
}

/// Why the integration stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TerminationKind {
    /// Reached t_end.
    Completed,
    /// |x| grew past the blow-up threshold or became non-finite.
    Blowup,
    /// Step size underflow or step budget exhausted.
    StepLimit,
    /// Too many events in a short time (Zeno/chattering).
    Chattering,
    /// Repulsive sliding reached: solutions are not unique.
    Escaping,
}

/// Termination with time and message.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Termination {
    /// Kind.
    pub kind: TerminationKind,
    /// Time reached (s).
    pub t: f64,
    /// Explanation for a person.
    pub message: String,
}

/// Integrator statistics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand side evaluations.
    pub rhs_evals: usize,
    /// Integration wall time (s).
    pub elapsed_secs: f64,
}

/// Which piece of the Filippov system a sample was on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Mode {
    /// F⁺ in S⁺.
    Plus,
    /// F⁻ in S⁻.
    Minus,
    /// Sliding on Σ.
    Sliding,
    /// A smooth field (open loop, continuous law, regularised).
    Smooth,
}

/// A simulated trajectory sampled on a uniform grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// Initial state.
    pub initial: Vec<f64>,
    /// Sample times (s).
    pub t: Vec<f64>,
    /// States at the sample times.
    pub states: Vec<Vec<f64>>,
    /// Input at the sample times (equivalent control while sliding).
    pub u: Vec<Vec<f64>>,
    /// Mode at each sample.
    #[serde(skip)]
    pub modes: Vec<Mode>,
    /// Discrete events.
    pub events: Vec<Event>,
    /// Why it stopped.
    pub termination: Termination,
    /// ∫ |u|² dt.
    pub effort: f64,
    /// Statistics.
    pub stats: Stats,
}

/// The C¹ transition function φ of the regularisation: (3s − s³)/2 on [−1, 1], sign(s) outside.
pub fn transition(s: f64) -> f64 {
    if s >= 1.0 {
        1.0
    } else if s <= -1.0 {
        -1.0
    } else {
        0.5 * s * (3.0 - s * s)
    }
}

/// Simulates from x0. Never panics or hangs; termination is always explicit.
pub fn simulate(sys: &System, x0: &[f64], opts: &SimOptions) -> Trajectory {
    let mut traj = integrate(sys, x0, opts);
    if opts.backward {
        reverse_time(&mut traj);
    }
    traj
}

/// Reports a trajectory integrated in s = −t at its real times t = −s.
fn reverse_time(traj: &mut Trajectory) {
    traj.t.iter_mut().for_each(|t| *t = -*t);
    traj.events.iter_mut().for_each(|e| e.t = -e.t);
    traj.termination.t = -traj.termination.t;
    traj.termination.message = format!("backward in time (s = −t): {}", traj.termination.message);
}

/// Integrates forward in the integration variable (t, or s = −t backward).
fn integrate(sys: &System, x0: &[f64], opts: &SimOptions) -> Trajectory {
    match opts.integrator {
        Integrator::Dopri5 => Simulation::<dopri5::Dopri5Tableau>::run(sys, x0, opts),
        Integrator::Dop853 => Simulation::<dop853::Dop853Tableau>::run(sys, x0, opts),
    }
}
