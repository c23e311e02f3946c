//! The integration loop: a [`Simulation`] holds the run's state (time, state, mode, step
//! size, samples, events) and advances it one attempted step at a time: try the step,
//! locate an event on its dense output, add the effort and the samples up to the step's end
//! or the event, then either move on or decide the mode at the event.

use std::collections::VecDeque;

use super::events::{Tracker, mode_on_sigma};
use super::fields::Fields;
use super::stepper::{Attempt, RungeKutta, Tableau};
use super::{
    Event, EventKind, Method, Mode, SimOptions, Stats, Termination, TerminationKind, Trajectory,
};
use crate::core::model::system::System;

/// 3-point Gauss–Legendre nodes and weights on [0, 1] (exact for degree 5).
const GAUSS_3: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];

/// The output grid: samples k = 0..=n at k·dt, plus t_end itself when it is not on the grid.
struct SampleGrid {
    t_end: f64,
    dt: f64,
    /// ⌊t_end/dt⌋: sample times past it are t_end.
    n: usize,
    /// The next sample to write.
    next: usize,
    /// One past the last sample.
    last: usize,
}

impl SampleGrid {
    fn new(t_end: f64, dt: f64) -> Self {
        let n = if dt > 0.0 {
            (t_end / dt).floor() as usize
        } else {
            0
        };
        // t_end on the grid (up to rounding) is the last grid point, not an extra sample.
        let on_grid = n > 0 && (n as f64 * dt - t_end).abs() <= 1e-12 * t_end.max(1.0);
        Self {
            t_end,
            dt,
            n,
            next: 0,
            last: if on_grid { n + 1 } else { n + 2 },
        }
    }

    fn time(&self, k: usize) -> f64 {
        if k > self.n {
            self.t_end
        } else {
            (k as f64 * self.dt).min(self.t_end)
        }
    }

    /// The next sample's time, if it is due by `t` (within rounding).
    fn due_by(&self, t: f64) -> Option<f64> {
        let ts = self.time(self.next);
        (self.next < self.last && ts <= t + 1e-13 * t.abs().max(1.0)).then_some(ts)
    }
}

/// One run of the event-driven integrator with the pair `T`.
pub(super) struct Simulation<'a, T: Tableau> {
    opts: &'a SimOptions,
    fields: Fields<'a>,
    rk: RungeKutta<T>,
    traj: Trajectory,
    grid: SampleGrid,
    /// The integration variable (t, or s = −t backward) and the state there.
    t: f64,
    x: Vec<f64>,
    mode: Mode,
    /// The step size to try next, and the largest allowed.
    h: f64,
    h_max: f64,
    /// Steps attempted (accepted and rejected).
    attempts: usize,
    events: Tracker,
    /// Times of the events within the chattering window.
    recent_events: VecDeque<f64>,
    u_buf: Vec<f64>,
    dx_buf: Vec<f64>,
    ytmp: Vec<f64>,
    started: web_time::Instant,
}

impl<'a, T: Tableau> Simulation<'a, T> {
    /// Integrates from x0 (forward in the integration variable).
    pub(super) fn run(sys: &'a System, x0: &[f64], opts: &'a SimOptions) -> Trajectory {
        match Self::start(sys, x0, opts) {
            Ok(mut sim) => {
                while sim.step() {}
                sim.finish()
            }
            Err(traj) => *traj,
        }
    }

    /// The run set up at t = 0 with its first sample, or the trajectory if it ends there.
    fn start(sys: &'a System, x0: &[f64], opts: &'a SimOptions) -> Result<Self, Box<Trajectory>> {
        let started = web_time::Instant::now();
        let mut fields = Fields::new(sys, opts.backward);
        let rk = RungeKutta::new(sys.n);
        let mut traj = empty_trajectory(x0);
        if x0.iter().any(|v| !v.is_finite()) {
            let message = "initial state is not finite".into();
            terminate(&mut traj, TerminationKind::Blowup, 0.0, message);
            return Err(Box::new(traj));
        }
        let Some(mode) = initial_mode(&mut fields, opts.method, x0, sys.m, &mut traj) else {
            return Err(Box::new(traj));
        };
        let mut sim = Self {
            opts,
            fields,
            rk,
            traj,
            grid: SampleGrid::new(opts.t_end, opts.dt),
            t: 0.0,
            x: x0.to_vec(),
            mode,
            h: 0.0,
            h_max: (opts.t_end / 4.0).max(1e-12),
            attempts: 0,
            events: Tracker::new(),
            recent_events: VecDeque::new(),
            u_buf: vec![0.0; sys.m],
            dx_buf: vec![0.0; sys.n],
            ytmp: vec![0.0; sys.n],
            started,
        };
        sim.h = sim.initial_step();
        sim.sample_start();
        Ok(sim)
    }

    /// Hairer's initial step in the initial mode.
    fn initial_step(&mut self) -> f64 {
        let (rtol, atol, h_max) = (self.opts.rtol, self.opts.atol, self.h_max);
        let (rk, mut f, x) = self.stepper();
        rk.initial_step(&mut f, x, rtol, atol, h_max)
    }

    /// The stepper, the current mode's right-hand side and the state, borrowed together.
    // The closure's type cannot be named, so it cannot go behind a type alias.
    #[allow(clippy::type_complexity)]
    fn stepper(&mut self) -> (&mut RungeKutta<T>, impl FnMut(&[f64], &mut [f64]), &[f64]) {
        let (mode, method) = (self.mode, self.opts.method);
        let Self {
            fields,
            rk,
            u_buf,
            x,
            ..
        } = self;
        let f = move |y: &[f64], dy: &mut [f64]| fields.rhs(mode, method, y, dy, u_buf);
        (rk, f, x)
    }

    /// The sample at t = 0.
    fn sample_start(&mut self) {
        let method = self.opts.method;
        self.fields.rhs(
            self.mode,
            method,
            &self.x,
            &mut self.dx_buf,
            &mut self.u_buf,
        );
        if self.grid.next < self.grid.last && self.grid.time(0) <= 0.0 {
            push_sample(&mut self.traj, 0.0, &self.x, &self.u_buf, self.mode);
            self.grid.next = 1;
        }
    }

    /// Attempts one step, and on acceptance moves the run to its end or to the first event
    /// in it. False when the run is over.
    fn step(&mut self) -> bool {
        if self.t >= self.opts.t_end {
            return false;
        }
        let Some(h_step) = self.next_step_size() else {
            return false;
        };
        let att = self.attempt(h_step);
        if att.err > 1.0 {
            self.traj.stats.rejected += 1;
            self.h = att.h_next;
            return true;
        }
        self.accept(h_step);
        self.traj.stats.steps += 1;
        let t1 = self.t + h_step;
        let event = self.events.locate_event(
            &mut self.fields,
            &self.rk.dense,
            self.mode,
            (self.t, h_step),
            &self.x,
            &self.rk.y_new,
            &mut self.ytmp,
        );
        let t_stop = event.map_or(t1, |(te, _)| te);
        self.add_effort(t_stop);
        self.sample_until(t_stop);
        match event {
            None => self.advance_to(t1, att.h_next),
            Some((te, k)) => {
                if !self.enter_event(te, k, att, h_step) {
                    return false;
                }
            }
        }
        if self.blown_up() {
            return false;
        }
        self.events
            .carry_over(event.is_none() && self.mode != Mode::Sliding);
        true
    }

    /// The size of the next attempt, or None (terminated) when the step budget is spent or
    /// the step size underflows.
    fn next_step_size(&mut self) -> Option<f64> {
        let (t, t_end) = (self.t, self.opts.t_end);
        self.attempts += 1;
        if self.attempts > self.opts.max_steps {
            let message = format!(
                "step budget of {} exhausted at t = {t:.6}",
                self.opts.max_steps
            );
            terminate(&mut self.traj, TerminationKind::StepLimit, t, message);
            return None;
        }
        let h_step = self.h.min(t_end - t).min(self.h_max);
        if h_step < 1e-14 * t.abs().max(1.0) && t_end - t > 1e-14 * t.abs().max(1.0) {
            let message = format!("step size underflow (h = {h_step:.3e}) at t = {t:.9}");
            terminate(&mut self.traj, TerminationKind::StepLimit, t, message);
            return None;
        }
        Some(h_step)
    }

    /// Tries a step of size h in the current mode.
    fn attempt(&mut self, h: f64) -> Attempt {
        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let (rk, mut f, x) = self.stepper();
        rk.try_step(&mut f, x, h, rtol, atol)
    }

    /// Accepts the attempted step of size h (builds its dense output).
    fn accept(&mut self, h: f64) {
        let t = self.t;
        let (rk, mut f, x) = self.stepper();
        rk.accept(&mut f, t, x, h);
    }

    /// Effort ∫|u|² dt over [t, t_stop] by 3-point Gauss–Legendre on the dense output
    /// (exact for polynomials of degree 5; the dense output is of order 4 or 7).
    fn add_effort(&mut self, t_stop: f64) {
        let (t, method) = (self.t, self.opts.method);
        let mut acc = 0.0;
        for (theta, w) in GAUSS_3 {
            self.rk.dense.eval(t + theta * (t_stop - t), &mut self.ytmp);
            self.fields.input(
                self.mode,
                method,
                &self.ytmp,
                &mut self.dx_buf,
                &mut self.u_buf,
            );
            acc += w * self.u_buf.iter().map(|v| v * v).sum::<f64>();
        }
        self.traj.effort += (t_stop - t) * acc;
    }

    /// Samples in (t, t_stop] (and exactly at t_stop if it is a sample time).
    fn sample_until(&mut self, t_stop: f64) {
        let method = self.opts.method;
        while let Some(ts) = self.grid.due_by(t_stop) {
            self.rk.dense.eval(ts.min(t_stop), &mut self.ytmp);
            self.fields.rhs(
                self.mode,
                method,
                &self.ytmp,
                &mut self.dx_buf,
                &mut self.u_buf,
            );
            push_sample(&mut self.traj, ts, &self.ytmp, &self.u_buf, self.mode);
            self.grid.next += 1;
        }
    }

    /// Moves to the end of a step without an event; a sliding state is projected back onto Σ.
    fn advance_to(&mut self, t1: f64, h_next: f64) {
        self.t = t1;
        self.x.copy_from_slice(&self.rk.y_new);
        if self.mode == Mode::Sliding {
            self.fields.project(&mut self.x);
            self.rk.reset();
        }
        self.h = h_next;
    }

    /// Moves to the event at te of event function k and decides the mode there. False
    /// when the run ends there (chattering, repulsive sliding).
    fn enter_event(&mut self, te: f64, k: usize, att: Attempt, h_step: f64) -> bool {
        self.rk.dense.eval(te, &mut self.x);
        self.t = te;
        self.rk.reset();
        if self.chattering(te) {
            return false;
        }
        let Some(mode) = self.mode_after_event(te, k) else {
            return false;
        };
        self.mode = mode;
        // Keep the step size; the next step restarts from the event state.
        self.h = att.h_next.min(h_step).max(1e-10 * self.opts.t_end.max(1.0));
        true
    }

    /// The chattering guard: too many events within a short window, or too many in all.
    fn chattering(&mut self, te: f64) -> bool {
        self.recent_events.push_back(te);
        let window = 1e-9_f64.max(1e-7 * self.opts.t_end);
        while self
            .recent_events
            .front()
            .is_some_and(|&t0| te - t0 > window)
        {
            self.recent_events.pop_front();
        }
        let n_events = self.traj.events.len();
        if self.recent_events.len() <= 20 && n_events < self.opts.max_events {
            return false;
        }
        let message = format!(
            "chattering: {n_events} events, the last {} within {window:.1e} s, at t = {te:.9}",
            self.recent_events.len()
        );
        terminate(&mut self.traj, TerminationKind::Chattering, te, message);
        true
    }

    /// The mode after event function k fired at te (None: the run ends there).
    fn mode_after_event(&mut self, te: f64, k: usize) -> Option<Mode> {
        match self.mode {
            Mode::Plus | Mode::Minus => self.decide_at_sigma(te),
            Mode::Sliding => {
                self.record(te, EventKind::SlidingEnd);
                Some(if k == 0 { Mode::Plus } else { Mode::Minus })
            }
            Mode::Smooth => Some(Mode::Smooth),
        }
    }

    /// Arrival on Σ from S⁺ or S⁻: crossing when both fields point the same way, sliding
    /// when both point at Σ, staying put on a grazing contact, escaping on repulsive sliding.
    fn decide_at_sigma(&mut self, te: f64) -> Option<Mode> {
        self.fields.project(&mut self.x);
        let (sp, sm) = self.fields.sigmas(&self.x);
        let scale = sp.abs().max(sm.abs());
        match mode_on_sigma(sp, sm, scale) {
            Some(Mode::Sliding) => {
                self.record(te, EventKind::SlidingStart);
                Some(Mode::Sliding)
            }
            Some(md) => {
                if md != self.mode {
                    self.record(te, EventKind::Crossing);
                }
                Some(md)
            }
            None => {
                let message = format!(
                    "reached repulsive sliding on Σ at t = {te:.9} (σ⁺ = {sp:.3e}, σ⁻ = {sm:.3e}): solutions are not unique"
                );
                terminate(&mut self.traj, TerminationKind::Escaping, te, message);
                None
            }
        }
    }

    /// Records an event at the current state.
    fn record(&mut self, t: f64, kind: EventKind) {
        self.traj.events.push(Event {
            t,
            kind,
            state: self.x.clone(),
        });
    }

    /// Terminates with a blow-up when the state is non-finite or past the threshold.
    fn blown_up(&mut self) -> bool {
        let x = &self.x;
        if !(x.iter().any(|v| !v.is_finite()) || x.iter().any(|v| v.abs() > self.opts.blowup)) {
            return false;
        }
        let (t, norm) = (self.t, x.iter().fold(0.0f64, |a, v| a.max(v.abs())));
        let message = format!(
            "blow-up: |x|∞ = {norm:.3e} exceeded {:.1e} at t = {t:.9}",
            self.opts.blowup
        );
        terminate(&mut self.traj, TerminationKind::Blowup, t, message);
        true
    }

    /// The trajectory with its termination and statistics.
    fn finish(mut self) -> Trajectory {
        let t = self.t;
        if self.traj.termination.kind == TerminationKind::Completed {
            self.traj.termination.t = t;
            self.traj.termination.message = format!("completed at t = {t}");
        }
        self.traj.stats.rhs_evals = self.rk.rhs_evals;
        self.traj.stats.elapsed_secs = self.started.elapsed().as_secs_f64();
        self.traj
    }
}

/// The mode at x0: for the Filippov method from the sign of H, or from σ± on Σ; None when
/// the run ends there (H undefined, repulsive sliding), with the termination written.
fn initial_mode(
    fields: &mut Fields<'_>,
    method: Method,
    x: &[f64],
    m: usize,
    traj: &mut Trajectory,
) -> Option<Mode> {
    if method != Method::Filippov {
        return Some(Mode::Smooth);
    }
    let h = fields.ev.h_value(x);
    if !h.is_finite() {
        let message = format!("H is undefined at the initial state ({h})");
        terminate(traj, TerminationKind::Blowup, 0.0, message);
        return None;
    }
    if h.abs() > 1e-12 {
        return Some(if h > 0.0 { Mode::Plus } else { Mode::Minus });
    }
    let (sp, sm) = fields.sigmas(x);
    match mode_on_sigma(sp, sm, sp.abs().max(sm.abs())) {
        Some(md) => {
            if md == Mode::Sliding {
                traj.events.push(Event {
                    t: 0.0,
                    kind: EventKind::SlidingStart,
                    state: x.to_vec(),
                });
            }
            Some(md)
        }
        None => {
            let message = format!(
                "the initial state lies on repulsive sliding (σ⁺ = {sp:.3e} > 0 > σ⁻ = {sm:.3e}): solutions are not unique"
            );
            terminate(traj, TerminationKind::Escaping, 0.0, message);
            push_sample(traj, 0.0, x, &vec![0.0; m], Mode::Sliding);
            None
        }
    }
}

/// A trajectory from x0 with nothing in it yet.
fn empty_trajectory(x0: &[f64]) -> Trajectory {
    Trajectory {
        initial: x0.to_vec(),
        t: Vec::new(),
        states: Vec::new(),
        u: Vec::new(),
        modes: Vec::new(),
        events: Vec::new(),
        termination: Termination {
            kind: TerminationKind::Completed,
            t: 0.0,
            message: String::new(),
        },
        effort: 0.0,
        stats: Stats::default(),
    }
}

fn terminate(traj: &mut Trajectory, kind: TerminationKind, t: f64, message: String) {
    traj.termination = Termination { kind, t, message };
}

fn push_sample(traj: &mut Trajectory, t: f64, x: &[f64], u: &[f64], mode: Mode) {
    traj.t.push(t);
    traj.states.push(x.to_vec());
    traj.u.push(u.to_vec());
    traj.modes.push(mode);
}
