//! The event-driven Filippov simulator (after Piiroinen & Kuznetsov, ACM TOMS 34(3), 2008).
//!
//! One smooth mode is integrated at a time with DOPRI5. H = 0 is located by root finding on
//! the dense output; at Σ the signs of σ± = ∇H·F± decide between crossing, attractive
//! sliding (integrated with the Filippov convex combination and projected back onto Σ) and
//! repulsive sliding (reported as `escaping`, since solutions are not unique there). Sliding
//! ends where σ⁺ or σ⁻ reaches 0. The regularised system f_ε of Sotomayor–Teixeira is a
//! second mode.

pub mod dop853;
pub mod rk;

use serde::Serialize;

use crate::core::model::measure::Norm;
use crate::core::model::system::{Evaluator, Field, System};
pub use rk::Integrator;
use rk::Stepper;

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

struct Fields<'a> {
    ev: Evaluator<'a>,
    /// +1 forward in time, −1 backward (every field is reversed).
    sign: f64,
    n: usize,
    m: usize,
    fp: Vec<f64>,
    fm: Vec<f64>,
    up: Vec<f64>,
    um: Vec<f64>,
    grad: Vec<f64>,
}

impl<'a> Fields<'a> {
    fn new(sys: &'a System, backward: bool) -> Self {
        let (n, m) = (sys.n, sys.m);
        Self {
            ev: sys.evaluator(),
            sign: if backward { -1.0 } else { 1.0 },
            n,
            m,
            fp: vec![0.0; n],
            fm: vec![0.0; n],
            up: vec![0.0; m],
            um: vec![0.0; m],
            grad: vec![0.0; n],
        }
    }

    /// σ± = ∇H·F± at x (also leaves F±, u±, ∇H in the buffers).
    fn sigmas(&mut self, x: &[f64]) -> (f64, f64) {
        self.both(x);
        self.ev.grad_h(x, &mut self.grad);
        let sp: f64 = self.grad.iter().zip(&self.fp).map(|(g, f)| g * f).sum();
        let sm: f64 = self.grad.iter().zip(&self.fm).map(|(g, f)| g * f).sum();
        (sp, sm)
    }

    /// F⁺ and F⁻ (time-reversed when integrating backward) into `fp`, `fm`.
    fn both(&mut self, x: &[f64]) {
        self.ev.field(Field::Plus, x, &mut self.fp, &mut self.up);
        self.ev.field(Field::Minus, x, &mut self.fm, &mut self.um);
        if self.sign < 0.0 {
            self.fp
                .iter_mut()
                .chain(self.fm.iter_mut())
                .for_each(|v| *v = -*v);
        }
    }

    /// One field (time-reversed when integrating backward).
    fn field(&mut self, which: Field, x: &[f64], dx: &mut [f64], u: &mut [f64]) {
        self.ev.field(which, x, dx, u);
        if self.sign < 0.0 {
            dx.iter_mut().for_each(|v| *v = -*v);
        }
    }

    /// The right-hand side of a mode; writes u into `u`.
    fn rhs(&mut self, mode: Mode, method: Method, x: &[f64], dx: &mut [f64], u: &mut [f64]) {
        match (mode, method) {
            (Mode::Plus, _) => self.field(Field::Plus, x, dx, u),
            (Mode::Minus, _) => self.field(Field::Minus, x, dx, u),
            (Mode::Sliding, _) => {
                let (sp, sm) = self.sigmas(x);
                let den = sm - sp;
                let alpha = if den.abs() > 0.0 { sm / den } else { 0.5 };
                for i in 0..self.n {
                    dx[i] = alpha * self.fp[i] + (1.0 - alpha) * self.fm[i];
                }
                for k in 0..self.m {
                    u[k] = alpha * self.up[k] + (1.0 - alpha) * self.um[k];
                }
            }
            (Mode::Smooth, Method::OpenLoop) => self.field(Field::Open, x, dx, u),
            (Mode::Smooth, Method::Continuous) => self.field(Field::Continuous, x, dx, u),
            (Mode::Smooth, Method::Regularized { eps }) => {
                let h = self.ev.h_value(x);
                let phi = transition(h / eps);
                self.both(x);
                let (wp, wm) = (0.5 * (1.0 + phi), 0.5 * (1.0 - phi));
                for i in 0..self.n {
                    dx[i] = wp * self.fp[i] + wm * self.fm[i];
                }
                for k in 0..self.m {
                    u[k] = wp * self.up[k] + wm * self.um[k];
                }
            }
            (Mode::Smooth, Method::Filippov) => self.field(Field::Minus, x, dx, u),
        }
    }

    /// The input u of a mode at x (the field only where u depends on it).
    fn input(&mut self, mode: Mode, method: Method, x: &[f64], dx: &mut [f64], u: &mut [f64]) {
        match (mode, method) {
            (Mode::Plus, _) => self.ev.input(Field::Plus, x, u),
            (Mode::Minus, _) | (Mode::Smooth, Method::Filippov) => {
                self.ev.input(Field::Minus, x, u)
            }
            (Mode::Smooth, Method::OpenLoop) => self.ev.input(Field::Open, x, u),
            (Mode::Smooth, Method::Continuous) => self.ev.input(Field::Continuous, x, u),
            _ => self.rhs(mode, method, x, dx, u),
        }
    }

    /// Projects x onto Σ along ∇H (a few Newton steps).
    fn project(&mut self, x: &mut [f64]) {
        for _ in 0..3 {
            let h = self.ev.h_value(x);
            if !h.is_finite() || h == 0.0 {
                return;
            }
            self.ev.grad_h(x, &mut self.grad);
            let g2: f64 = self.grad.iter().map(|g| g * g).sum();
            if g2 <= 0.0 || !g2.is_finite() {
                return;
            }
            for i in 0..self.n {
                x[i] -= h * self.grad[i] / g2;
            }
            if h.abs() < 1e-15 {
                return;
            }
        }
    }
}

/// Event functions of a mode: their values at x.
fn event_values(fields: &mut Fields<'_>, mode: Mode, x: &[f64], out: &mut [f64; 2]) {
    match mode {
        Mode::Plus | Mode::Minus => {
            out[0] = fields.ev.h_value(x);
            out[1] = 0.0;
        }
        Mode::Sliding => {
            let (sp, sm) = fields.sigmas(x);
            out[0] = sp;
            out[1] = sm;
        }
        Mode::Smooth => {
            out[0] = 0.0;
            out[1] = 0.0;
        }
    }
}

/// Whether event function k signals an event (value on the wrong side) in a mode.
fn wrong_side(mode: Mode, k: usize, v: f64) -> bool {
    match (mode, k) {
        (Mode::Plus, 0) => v < 0.0,
        (Mode::Minus, 0) => v > 0.0,
        (Mode::Sliding, 0) => v > 0.0, // σ⁺ became positive: leave into S⁺
        (Mode::Sliding, 1) => v < 0.0, // σ⁻ became negative: leave into S⁻
        _ => false,
    }
}

fn n_event_fns(mode: Mode) -> usize {
    match mode {
        Mode::Plus | Mode::Minus => 1,
        Mode::Sliding => 2,
        Mode::Smooth => 0,
    }
}

/// Decides the mode at a point on (or next to) Σ from σ±. Returns None for repulsive sliding.
fn mode_on_sigma(sp: f64, sm: f64, scale: f64) -> Option<Mode> {
    let tol = 1e-12 * scale.max(1e-300);
    if sp > tol && sm > tol {
        Some(Mode::Plus)
    } else if sp < -tol && sm < -tol {
        Some(Mode::Minus)
    } else if sp <= tol && sm >= -tol {
        // attractive (or tangential) sliding
        Some(Mode::Sliding)
    } else {
        None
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
    let started = web_time::Instant::now();
    let n = sys.n;
    let m = sys.m;
    let mut fields = Fields::new(sys, opts.backward);
    let mut rk = Stepper::new(opts.integrator, n);
    let mut traj = Trajectory {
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
    };
    let t_end = opts.t_end;
    let dt = opts.dt;
    let n_samples = if dt > 0.0 {
        (t_end / dt).floor() as usize
    } else {
        0
    };
    let sample_time = |k: usize| -> f64 {
        if k > n_samples {
            t_end
        } else {
            (k as f64 * dt).min(t_end)
        }
    };
    let mut next_sample = 0usize;
    // Samples k = 0..=n_samples at k·dt, plus t_end itself when it is not on the grid.
    let n_samples =
        if n_samples > 0 && (n_samples as f64 * dt - t_end).abs() <= 1e-12 * t_end.max(1.0) {
            n_samples - 1
        } else {
            n_samples
        };
    let last_sample = n_samples + 2;

    let mut x = x0.to_vec();
    let mut t = 0.0;
    let terminate = |traj: &mut Trajectory, kind, t: f64, message: String| {
        traj.termination = Termination { kind, t, message };
    };
    if x.iter().any(|v| !v.is_finite()) {
        terminate(
            &mut traj,
            TerminationKind::Blowup,
            0.0,
            "initial state is not finite".into(),
        );
        return traj;
    }

    // Initial mode.
    let mut mode = match opts.method {
        Method::Filippov => {
            let h = fields.ev.h_value(&x);
            if !h.is_finite() {
                terminate(
                    &mut traj,
                    TerminationKind::Blowup,
                    0.0,
                    format!("H is undefined at the initial state ({h})"),
                );
                return traj;
            }
            if h.abs() <= 1e-12 {
                let (sp, sm) = fields.sigmas(&x);
                match mode_on_sigma(sp, sm, sp.abs().max(sm.abs())) {
                    Some(md) => {
                        if md == Mode::Sliding {
                            traj.events.push(Event {
                                t: 0.0,
                                kind: EventKind::SlidingStart,
                                state: x.clone(),
                            });
                        }
                        md
                    }
                    None => {
                        terminate(
                            &mut traj,
                            TerminationKind::Escaping,
                            0.0,
                            format!(
                                "the initial state lies on repulsive sliding (σ⁺ = {sp:.3e} > 0 > σ⁻ = {sm:.3e}): solutions are not unique"
                            ),
                        );
                        push_sample(&mut traj, 0.0, &x, &vec![0.0; m], Mode::Sliding);
                        return traj;
                    }
                }
            } else if h > 0.0 {
                Mode::Plus
            } else {
                Mode::Minus
            }
        }
        _ => Mode::Smooth,
    };

    let method = opts.method;
    let (rtol, atol) = (opts.rtol, opts.atol);
    let mut u_buf = vec![0.0; m];
    let mut dx_buf = vec![0.0; n];
    let mut ytmp = vec![0.0; n];
    let h_max = (t_end / 4.0).max(1e-12);
    let mut h = {
        let mut f = |y: &[f64], dy: &mut [f64]| fields.rhs(mode, method, y, dy, &mut u_buf);
        rk.initial_step(&mut f, &x, rtol, atol, h_max)
    };
    // Sample at t = 0.
    fields.rhs(mode, method, &x, &mut dx_buf, &mut u_buf);
    if next_sample < last_sample && sample_time(0) <= 0.0 {
        push_sample(&mut traj, 0.0, &x, &u_buf, mode);
        next_sample = 1;
    }
    let mut recent_events: std::collections::VecDeque<f64> = std::collections::VecDeque::new();
    let mut ev_end = [0.0f64; 2];
    let mut ev_start = [0.0f64; 2];
    let mut ev_start_valid = false;
    let mut ev_mid = [0.0f64; 2];
    let mut attempts = 0usize;

    'outer: loop {
        if t >= t_end {
            break;
        }
        attempts += 1;
        if attempts > opts.max_steps {
            terminate(
                &mut traj,
                TerminationKind::StepLimit,
                t,
                format!("step budget of {} exhausted at t = {t:.6}", opts.max_steps),
            );
            break;
        }
        let h_step = h.min(t_end - t).min(h_max);
        if h_step < 1e-14 * t.abs().max(1.0) && t_end - t > 1e-14 * t.abs().max(1.0) {
            terminate(
                &mut traj,
                TerminationKind::StepLimit,
                t,
                format!("step size underflow (h = {h_step:.3e}) at t = {t:.9}"),
            );
            break;
        }
        let att = {
            let mut f = |y: &[f64], dy: &mut [f64]| fields.rhs(mode, method, y, dy, &mut u_buf);
            rk.try_step(&mut f, &x, h_step, rtol, atol)
        };
        if att.err > 1.0 {
            traj.stats.rejected += 1;
            h = att.h_next;
            continue;
        }
        {
            let mut f = |y: &[f64], dy: &mut [f64]| fields.rhs(mode, method, y, dy, &mut u_buf);
            rk.accept(&mut f, t, &x, h_step);
        }

        traj.stats.steps += 1;
        let t1 = t + h_step;

        // Event detection on the dense output. The start is on the correct side by
        // construction (also right after an event); the end is always checked, and the
        // midpoint too when the step moves an event function by more than half its distance
        // to zero, which is where a double crossing inside one step can hide.
        let nev = n_event_fns(mode);
        let mut event: Option<(f64, usize)> = None;
        if nev > 0 {
            if !ev_start_valid {
                event_values(&mut fields, mode, &x, &mut ev_start);
            }
            event_values(&mut fields, mode, rk.y_new(), &mut ev_end);
            let mut mid_done = false;
            for k in 0..nev {
                let e_wrong = wrong_side(mode, k, ev_end[k]);
                let near =
                    ev_start[k].abs().min(ev_end[k].abs()) < 2.0 * (ev_end[k] - ev_start[k]).abs();
                let m_wrong = if !e_wrong && near {
                    if !mid_done {
                        rk.dense().eval(t + 0.5 * h_step, &mut ytmp);
                        event_values(&mut fields, mode, &ytmp, &mut ev_mid);
                        mid_done = true;
                    }
                    wrong_side(mode, k, ev_mid[k])
                } else {
                    false
                };
                if !(m_wrong || e_wrong) {
                    continue;
                }
                let (lo, hi) = if m_wrong {
                    (t, t + 0.5 * h_step)
                } else {
                    (t, t1)
                };
                let te = locate(&mut fields, rk.dense(), mode, k, lo, hi, &mut ytmp);
                if event.is_none_or(|(tb, _)| te < tb) {
                    event = Some((te, k));
                }
            }
        }
        let t_stop = event.map_or(t1, |(te, _)| te);

        // Effort ∫|u|² dt over [t, t_stop] by 3-point Gauss–Legendre on the dense output
        // (exact for polynomials of degree 5; the dense output is of order 4 or 7).
        {
            const NODES: [(f64, f64); 3] = [
                (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
                (0.5, 8.0 / 18.0),
                (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
            ];
            let mut acc = 0.0;
            for (theta, w) in NODES {
                rk.dense().eval(t + theta * (t_stop - t), &mut ytmp);
                fields.input(mode, method, &ytmp, &mut dx_buf, &mut u_buf);
                acc += w * u_buf.iter().map(|v| v * v).sum::<f64>();
            }
            traj.effort += (t_stop - t) * acc;
        }

        // Samples in (t, t_stop] (and exactly at t_stop if it is a sample time).
        while next_sample < last_sample
            && sample_time(next_sample) <= t_stop + 1e-13 * t_stop.abs().max(1.0)
        {
            let ts = sample_time(next_sample).min(t_stop);
            rk.dense().eval(ts, &mut ytmp);
            fields.rhs(mode, method, &ytmp, &mut dx_buf, &mut u_buf);
            push_sample(&mut traj, sample_time(next_sample), &ytmp, &u_buf, mode);
            next_sample += 1;
        }

        match event {
            None => {
                t = t1;
                x.copy_from_slice(rk.y_new());
                if mode == Mode::Sliding {
                    fields.project(&mut x);
                    rk.reset();
                }
                h = att.h_next;
            }
            Some((te, k)) => {
                rk.dense().eval(te, &mut x);
                t = te;
                rk.reset();
                // Chattering guard.
                recent_events.push_back(te);
                let window = 1e-9_f64.max(1e-7 * t_end);
                while recent_events.front().is_some_and(|&t0| te - t0 > window) {
                    recent_events.pop_front();
                }
                if recent_events.len() > 20 || traj.events.len() >= opts.max_events {
                    let n_events = traj.events.len();
                    terminate(
                        &mut traj,
                        TerminationKind::Chattering,
                        te,
                        format!(
                            "chattering: {n_events} events, the last {} within {window:.1e} s, at t = {te:.9}",
                            recent_events.len()
                        ),
                    );
                    break 'outer;
                }
                let new_mode = match (mode, k) {
                    (Mode::Plus | Mode::Minus, _) => {
                        fields.project(&mut x);
                        let (sp, sm) = fields.sigmas(&x);
                        let scale = sp.abs().max(sm.abs());
                        // Crossing when both fields point the same way, sliding when both point
                        // at Σ, staying put on a grazing contact, escaping on repulsive sliding.
                        let md = mode_on_sigma(sp, sm, scale);
                        match md {
                            Some(Mode::Sliding) => {
                                traj.events.push(Event {
                                    t: te,
                                    kind: EventKind::SlidingStart,
                                    state: x.clone(),
                                });
                                Mode::Sliding
                            }
                            Some(md) => {
                                if md != mode {
                                    traj.events.push(Event {
                                        t: te,
                                        kind: EventKind::Crossing,
                                        state: x.clone(),
                                    });
                                }
                                md
                            }
                            None => {
                                terminate(
                                    &mut traj,
                                    TerminationKind::Escaping,
                                    te,
                                    format!(
                                        "reached repulsive sliding on Σ at t = {te:.9} (σ⁺ = {sp:.3e}, σ⁻ = {sm:.3e}): solutions are not unique"
                                    ),
                                );
                                break 'outer;
                            }
                        }
                    }
                    (Mode::Sliding, kk) => {
                        traj.events.push(Event {
                            t: te,
                            kind: EventKind::SlidingEnd,
                            state: x.clone(),
                        });
                        if kk == 0 { Mode::Plus } else { Mode::Minus }
                    }
                    (Mode::Smooth, _) => Mode::Smooth,
                };
                mode = new_mode;
                // Keep the step size; the next step restarts from the event state.
                h = att.h_next.min(h_step).max(1e-10 * t_end.max(1.0));
            }
        }
        if x.iter().any(|v| !v.is_finite()) || x.iter().any(|v| v.abs() > opts.blowup) {
            let norm = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            terminate(
                &mut traj,
                TerminationKind::Blowup,
                t,
                format!(
                    "blow-up: |x|∞ = {norm:.3e} exceeded {:.1e} at t = {t:.9}",
                    opts.blowup
                ),
            );
            break;
        }
        if event.is_none() && mode != Mode::Sliding {
            // x = y_new: the event values at the new start are already known.
            std::mem::swap(&mut ev_start, &mut ev_end);
            ev_start_valid = true;
        } else {
            ev_start_valid = false;
        }
    }
    if traj.termination.kind == TerminationKind::Completed {
        traj.termination.t = t;
        traj.termination.message = format!("completed at t = {t}");
    }
    traj.stats.rhs_evals = rk.rhs_evals();
    traj.stats.elapsed_secs = started.elapsed().as_secs_f64();
    traj
}

fn push_sample(traj: &mut Trajectory, t: f64, x: &[f64], u: &[f64], mode: Mode) {
    traj.t.push(t);
    traj.states.push(x.to_vec());
    traj.u.push(u.to_vec());
    traj.modes.push(mode);
}

/// Finds the first time in [lo, hi] where event function k crosses to the wrong side,
/// by Illinois regula falsi on the dense output. `lo` is on the correct side.
fn locate(
    fields: &mut Fields<'_>,
    dense: &rk::Dense,
    mode: Mode,
    k: usize,
    lo: f64,
    hi: f64,
    buf: &mut [f64],
) -> f64 {
    let mut vals = [0.0f64; 2];
    let mut g = |t: f64, fields: &mut Fields<'_>, buf: &mut [f64]| -> f64 {
        dense.eval(t, buf);
        event_values(fields, mode, buf, &mut vals);
        vals[k]
    };
    let (mut a, mut b) = (lo, hi);
    let mut fa = g(a, fields, buf);
    let mut fb = g(b, fields, buf);
    // If the start value is already on the wrong side (e.g. a segment that began on Σ),
    // treat it as just on the correct side.
    if wrong_side(mode, k, fa) || fa == 0.0 {
        fa = if wrong_side(mode, k, -1.0) {
            1e-300
        } else {
            -1e-300
        };
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if (b - a).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0) {
            break;
        }
        let mut c = if fb != fa {
            b - fb * (b - a) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        if !(c > a && c < b && c.is_finite()) {
            c = 0.5 * (a + b);
        }
        let fc = g(c, fields, buf);
        if wrong_side(mode, k, fc) || fc == 0.0 {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    b
}

/// Distance between two trajectories and the bound of Theorem 1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distance {
    /// Common sample times (s).
    pub t: Vec<f64>,
    /// |x(t) − y(t)| in the scenario's norm.
    pub value: Vec<f64>,
    /// Norm name.
    pub norm: String,
}

/// The bound K e^{−ct}|x0 − y0| and the first time it is violated.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bound {
    /// Overshoot constant (1 when the distance is measured in the norm of the measure).
    #[serde(rename = "K")]
    pub k: f64,
    /// Rate c.
    pub c: f64,
    /// First sample time where |x − y| > K e^{−ct}|x0 − y0| (with 1e-9 relative slack).
    pub violated_at: Option<f64>,
    /// Rate fitted by least squares to log|x − y| (None when too few usable samples).
    pub fitted_rate: Option<f64>,
}

/// Compares two trajectories on their common samples.
pub fn distance_and_bound(
    a: &Trajectory,
    b: &Trajectory,
    norm: &Norm,
    c: f64,
) -> (Distance, Bound) {
    let len = a.t.len().min(b.t.len());
    let mut t = Vec::with_capacity(len);
    let mut value = Vec::with_capacity(len);
    let mut diff = vec![0.0; a.initial.len()];
    for i in 0..len {
        for (d, (p, q)) in diff.iter_mut().zip(a.states[i].iter().zip(&b.states[i])) {
            *d = p - q;
        }
        t.push(a.t[i]);
        value.push(norm.norm_vec(&diff));
    }
    let d0 = value.first().copied().unwrap_or(0.0);
    let mut violated_at = None;
    for i in 0..len {
        let bound = d0 * (-c * t[i]).exp();
        if value[i] > bound * (1.0 + 1e-9) + 1e-14 * d0 {
            violated_at = Some(t[i]);
            break;
        }
    }
    // Least-squares slope of log distance (where above round-off).
    let floor = 1e-12 * d0.max(1e-300);
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(&value)
        .filter(|(_, v)| **v > floor && v.is_finite())
        .map(|(t, v)| (*t, v.ln()))
        .collect();
    let fitted_rate = if pts.len() >= 3 {
        let nn = pts.len() as f64;
        let mt = pts.iter().map(|p| p.0).sum::<f64>() / nn;
        let ml = pts.iter().map(|p| p.1).sum::<f64>() / nn;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
        if sxx > 0.0 { Some(-sxy / sxx) } else { None }
    } else {
        None
    };
    (
        Distance {
            t,
            value,
            norm: norm.kind.as_str().to_string(),
        },
        Bound {
            k: 1.0,
            c,
            violated_at,
            fitted_rate,
        },
    )
}
