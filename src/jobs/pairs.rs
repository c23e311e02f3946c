//! The trajectory pairs the user keeps (typed or clicked, forward or backward in time), each
//! simulated for the system on screen (closed loop, open loop, disturbed where the scenario
//! has a disturbance); their CSV is `ui::csv`. The panel that lists them is
//! [`views::pairs`](crate::ui::views::pairs).

use std::sync::Arc;

use crate::core::model::scenario::IntegratorKind;
use crate::core::model::system::System;
use crate::core::sim::{self, Bound, Distance, Method, SimOptions, Trajectory};

/// A simulated pair, closed loop and open loop.
#[derive(Debug, Clone)]
pub struct PairResult {
    /// The system the pair was simulated for (views hide a pair of another system).
    pub system: Arc<System>,
    /// The initial states x₀ and y₀.
    pub starts: [Vec<f64>; 2],
    /// Simulated backward in time (t from 0 down to −t_end).
    pub backward: bool,
    /// For a pair launched both ways in time: x(t) and y(t) backward from the same starts
    /// (t from 0 down to −t_end), the Filippov solutions the phase portrait draws before
    /// the starts; `x` and `y` are then the forward halves.
    pub reverse: Option<[Trajectory; 2]>,
    /// x(t) with the switched control.
    pub x: Trajectory,
    /// y(t) with the switched control.
    pub y: Trajectory,
    /// H along x(t) and y(t), at their samples.
    pub h: [Vec<f64>; 2],
    /// |x − y| and the bound, switched control.
    pub closed: (Distance, Bound),
    /// Open loop pair, when it completed at least partly.
    pub open: Option<(Trajectory, Trajectory, Distance)>,
    /// ∫|u|² of x with the switched law.
    pub effort_switched: f64,
    /// ∫|u|² of x with the continuous law (û from the scenario, or u+ everywhere).
    pub effort_continuous: f64,
    /// x(t) again under the scenario's `[disturbance]`, against the tube around y(t).
    pub disturbed: Option<DisturbedPair>,
}

/// A disturbed x(t) beside the nominal y(t), and the contraction tube they must stay in.
#[derive(Debug, Clone)]
pub struct DisturbedPair {
    /// x(t) with w on its channel.
    pub x: Trajectory,
    /// |x_w(t) − y(t)| at the samples both have.
    pub distance: Distance,
    /// The tube e^{−ct}|x₀ − y₀| + (w̄ G / c)(1 − e^{−ct}) at those samples.
    pub tube: Vec<f64>,
    /// w̄.
    pub bound: f64,
    /// G ≥ sup over C_d of |g_k| (intervals).
    pub gain: f64,
    /// The rate c used: the certificate's c̄ − δ ([`crate::core::verify::robust::tube_rate`]).
    pub rate: f64,
    /// The first sample outside the tube while both are in C_d.
    pub outside_at: Option<f64>,
    /// When one of them first left C_d (the tube is only promised inside).
    pub left_cd_at: Option<f64>,
}

/// Simulates x under the scenario's disturbance and checks it against the tube around y.
fn disturbed_pair(
    system: &System,
    x0: &[f64],
    y: &Trajectory,
    opts: &SimOptions,
) -> Option<DisturbedPair> {
    use crate::core::verify::robust::{Disturbance, disturbed, gain_bound, tube, tube_rate};
    let d = Disturbance::of(&system.scenario).ok()??;
    let dsys = System::new(&disturbed(&system.scenario, &d)).ok()?;
    let x = sim::simulate(&dsys, x0, opts);
    let (distance, _) = sim::distance_and_bound(&x, y, &system.norm, system.c_bar());
    let gain = gain_bound(system, d.input);
    let c = tube_rate(system);
    let d0 = distance.value.first().copied().unwrap_or(0.0);
    let tube: Vec<f64> = distance
        .t
        .iter()
        .map(|t| tube(d0, c, d.bound, gain, t.abs()))
        .collect();
    let region = system.scenario.region_box();
    let inside = |s: &[f64]| {
        s.iter()
            .zip(&region)
            .all(|(v, [lo, hi])| lo <= v && v <= hi)
    };
    let left_cd_at = (0..distance.t.len())
        .find(|&i| !(inside(&x.states[i]) && inside(&y.states[i])))
        .map(|i| distance.t[i]);
    let outside_at = (0..distance.t.len())
        .take_while(|&i| Some(distance.t[i]) != left_cd_at)
        .find(|&i| distance.value[i] > tube[i] * (1.0 + 1e-6) + 1e-9 * d0.max(1e-300))
        .map(|i| distance.t[i]);
    Some(DisturbedPair {
        x,
        distance,
        tube,
        bound: d.bound,
        gain,
        rate: c,
        outside_at,
        left_cd_at,
    })
}

/// Which way in time a pair is simulated from its starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Direction {
    /// t from 0 to t_end.
    Forward,
    /// t from 0 down to −t_end.
    Backward,
    /// Both: one curve through each start (pplane's default for a click).
    #[default]
    Both,
}

impl Direction {
    /// Every direction, in the order a menu lists them.
    pub const ALL: [Direction; 3] = [Direction::Both, Direction::Forward, Direction::Backward];

    /// What it means, for labels and readouts.
    pub fn label(self) -> &'static str {
        match self {
            Direction::Forward => "forward in time",
            Direction::Backward => "backward in time",
            Direction::Both => "forward and backward",
        }
    }
}

impl PairResult {
    /// The way in time the pair was simulated.
    pub fn direction(&self) -> Direction {
        match (self.backward, self.reverse.is_some()) {
            (true, _) => Direction::Backward,
            (false, true) => Direction::Both,
            (false, false) => Direction::Forward,
        }
    }
}

/// The simulator's options for a pair of a system: output every t_end/400 at most, the
/// scenario's tolerances.
pub fn pair_options(sys: &System, t_end: f64, backward: bool) -> SimOptions {
    let sc = &sys.scenario;
    SimOptions {
        t_end,
        dt: (t_end / 400.0).min(sc.simulation.dt.max(t_end / 4000.0)),
        rtol: sc.simulation.rtol.max(1e-10),
        atol: sc.simulation.atol,
        max_steps: 50_000,
        backward,
        integrator: match sc.simulation.integrator {
            IntegratorKind::Dop853 => sim::Integrator::Dop853,
            IntegratorKind::Dopri5 => sim::Integrator::Dopri5,
        },
        method: sc
            .simulation
            .eps
            .map_or(Method::Filippov, |eps| Method::Regularized { eps }),
        ..SimOptions::default()
    }
}

/// Simulates a pair in a [`Direction`]: [`simulate_pair`] forward or backward, or forward
/// with the closed loop's backward halves in [`PairResult::reverse`].
pub fn simulate_pair_in(
    system: &Arc<System>,
    starts: [&[f64]; 2],
    t_end: f64,
    direction: Direction,
) -> PairResult {
    let mut pair = simulate_pair(system, starts, t_end, direction == Direction::Backward);
    if direction == Direction::Both {
        let opts = pair_options(system, t_end, true);
        pair.reverse = Some(starts.map(|s| sim::simulate(system, s, &opts)));
    }
    pair
}

/// Simulates a pair for a system: both starts closed loop (Filippov), open loop and with the
/// continuous law (for the effort), forward or backward in time.
pub fn simulate_pair(
    system: &Arc<System>,
    [x0, y0]: [&[f64]; 2],
    t_end: f64,
    backward: bool,
) -> PairResult {
    let sys = system.as_ref();
    let opts = pair_options(sys, t_end, backward);
    let x = sim::simulate(sys, x0, &opts);
    let y = sim::simulate(sys, y0, &opts);
    let closed = sim::distance_and_bound(&x, &y, &sys.norm, sys.c_bar());
    let open_opts = SimOptions {
        method: Method::OpenLoop,
        ..opts.clone()
    };
    let xo = sim::simulate(sys, x0, &open_opts);
    let yo = sim::simulate(sys, y0, &open_opts);
    let (dist_open, _) = sim::distance_and_bound(&xo, &yo, &sys.norm, sys.c_bar());
    let cont = sim::simulate(
        sys,
        x0,
        &SimOptions {
            method: Method::Continuous,
            ..opts
        },
    );
    // The tube is a forward-time promise.
    let disturbed = if backward {
        None
    } else {
        disturbed_pair(sys, x0, &y, &opts)
    };
    let mut ev = sys.evaluator();
    let mut h_along =
        |t: &Trajectory| -> Vec<f64> { t.states.iter().map(|s| ev.h_value(s)).collect() };
    PairResult {
        system: Arc::clone(system),
        starts: [x0.to_vec(), y0.to_vec()],
        backward,
        reverse: None,
        effort_switched: x.effort,
        effort_continuous: cont.effort,
        h: [h_along(&x), h_along(&y)],
        x,
        y,
        closed,
        open: Some((xo, yo, dist_open)),
        disturbed,
    }
}

/// One kept pair.
#[derive(Debug, Clone)]
pub struct Pair {
    /// Stable identity (list position changes as pairs are deleted).
    pub id: u32,
    /// Drawn in the phase portrait and the decay plot.
    pub visible: bool,
    /// The simulation for the system on screen.
    pub result: PairResult,
}

/// The kept pairs, the selected one first in the time and decay plots.
#[derive(Debug, Clone, Default)]
pub struct Pairs {
    /// In the order they were added.
    pub list: Vec<Pair>,
    /// The pair the time plots, the decay plot and the effort show.
    pub selected: Option<u32>,
    next_id: u32,
}

impl Pairs {
    /// At most this many pairs are kept; adding one more drops the oldest unselected.
    pub const MAX: usize = 12;

    /// The selected pair.
    pub fn selected(&self) -> Option<&Pair> {
        self.list.iter().find(|p| Some(p.id) == self.selected)
    }

    /// Position of a pair in the list (its colours follow it).
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.list.iter().position(|p| p.id == id)
    }

    /// Keeps a new pair and selects it; returns whether an old one had to be dropped.
    pub fn add(&mut self, result: PairResult) -> bool {
        let dropped = self.list.len() >= Self::MAX;
        if dropped && let Some(k) = self.list.iter().position(|p| Some(p.id) != self.selected) {
            self.list.remove(k);
        }
        let id = self.next_id;
        self.next_id += 1;
        self.list.push(Pair {
            id,
            visible: true,
            result,
        });
        self.selected = Some(id);
        dropped
    }

    /// Deletes a pair; the selection moves to the last one left.
    pub fn remove(&mut self, id: u32) {
        self.list.retain(|p| p.id != id);
        if self.selected == Some(id) {
            self.selected = self.list.last().map(|p| p.id);
        }
    }

    /// Re-simulates every pair for a new system. Pairs of another number of states cannot
    /// be, so then the list becomes the scenario's own pairs.
    pub fn rerun(&mut self, sys: &Arc<System>, t_end: f64) {
        let fits = !self.list.is_empty()
            && self
                .list
                .iter()
                .all(|p| p.result.starts.iter().all(|s| s.len() == sys.n));
        if fits {
            for p in &mut self.list {
                let [x0, y0] = &p.result.starts;
                p.result = simulate_pair_in(sys, [x0, y0], t_end, p.result.direction());
            }
        } else {
            self.list.clear();
            self.selected = None;
            for p in &sys.scenario.pairs {
                self.add(simulate_pair(sys, [&p.x0, &p.y0], t_end, false));
            }
            self.selected = self.list.first().map(|p| p.id);
        }
    }
}
