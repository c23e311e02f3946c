//! One embedded Runge–Kutta stepper for both Dormand–Prince pairs: the stages, the step-size
//! factor, first-same-as-last and Hairer's dense output are written once here, over a
//! [`Tableau`] that supplies the coefficients and its error estimator ([`super::dopri5`],
//! [`super::dop853`]).

/// A sparse row of a Butcher tableau: (stage j, coefficient), zeros left out.
pub type Row = Vec<(usize, f64)>;

/// The coefficients of an explicit pair, stage-indexed. Stage [`Tableau::STAGES`] is f at the
/// new point (first same as last); the stages after it exist for the dense output only.
#[derive(Debug, Clone)]
pub struct Coefficients {
    /// Per stage s: its state is y + h Σ_j a_sj k_j (the FSAL stage's row is unused).
    pub a: Vec<Row>,
    /// Weights of the solution that is propagated: y_new = y + h Σ b_j k_j.
    pub b: Row,
    /// Hairer's dense-output rows after the first four (which every pair shares):
    /// r_(4+l) = h Σ_j d_lj k_j.
    pub dense: Vec<Row>,
}

impl Coefficients {
    /// Keeps the non-zero entries of a dense row.
    pub fn sparse(row: &[f64]) -> Row {
        row.iter()
            .enumerate()
            .filter(|(_, v)| **v != 0.0)
            .map(|(j, v)| (j, *v))
            .collect()
    }

    /// Number of stages, the dense output's included.
    fn stages(&self) -> usize {
        self.a.len()
    }
}

/// The stage derivatives of one step, stage-major: k[s·n + i].
#[derive(Debug, Clone)]
pub struct Stages {
    n: usize,
    k: Vec<f64>,
}

impl Stages {
    fn new(n: usize, stages: usize) -> Self {
        Self {
            n,
            k: vec![0.0; n * stages],
        }
    }

    /// k_s.
    pub fn get(&self, s: usize) -> &[f64] {
        &self.k[s * self.n..(s + 1) * self.n]
    }

    fn get_mut(&mut self, s: usize) -> &mut [f64] {
        &mut self.k[s * self.n..(s + 1) * self.n]
    }

    /// Σ_j c_j k_j,i (component i) over a sparse row, summed in the row's order.
    pub fn dot(&self, row: &[(usize, f64)], i: usize) -> f64 {
        let mut acc = 0.0;
        for &(j, c) in row {
            acc += c * self.k[j * self.n + i];
        }
        acc
    }
}

/// An embedded explicit Runge–Kutta pair as [`RungeKutta`] drives it: the Butcher tableau,
/// its error estimator and its controller's constants.
pub trait Tableau: std::fmt::Debug + Clone + 'static {
    /// Order of the propagated solution (the initial step's heuristic and the controller's
    /// exponent 1/ORDER).
    const ORDER: f64;
    /// Bounds on the step-size factor of one attempt: (shrink at most to, grow at most to).
    const FACTOR: (f64, f64);
    /// Stages an attempt evaluates, k_0 included; stage `STAGES` is f at the new point.
    const STAGES: usize;
    /// Whether the error estimate uses f at the new point (DOPRI5's does), so that the
    /// attempt evaluates it; otherwise the acceptance does (DOP853).
    const ERROR_USES_FSAL: bool;

    /// The coefficients (built once).
    fn coefficients() -> &'static Coefficients;

    /// The scaled error norm of an attempt from y to y_new (accept when ≤ 1).
    fn error(k: &Stages, y: &[f64], y_new: &[f64], h: f64, rtol: f64, atol: f64) -> f64;
}

/// Dense output of one accepted step: y(t0 + θh) for θ ∈ [0, 1]. Holds Hairer's
/// coefficients: 5 vectors for DOPRI5 (order 4), 8 for DOP853 (order 7).
#[derive(Debug, Clone)]
pub struct Dense {
    /// Start of the step.
    pub t0: f64,
    /// Step size.
    pub h: f64,
    r: Vec<Vec<f64>>,
}

impl Dense {
    fn new(n: usize, rows: usize) -> Self {
        Self {
            t0: 0.0,
            h: 0.0,
            r: vec![vec![0.0; n]; rows],
        }
    }

    /// Writes y(t) into `out` (t within the step): Hairer's nested form
    /// r0 + θ(r1 + (1 − θ)(r2 + θ(r3 + (1 − θ)(r4 + …)))).
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let th = if self.h == 0.0 {
            0.0
        } else {
            (t - self.t0) / self.h
        };
        let th1 = 1.0 - th;
        let r = &self.r;
        let last = r.len() - 1;
        for (i, o) in out.iter_mut().enumerate() {
            let mut v = r[last][i];
            for j in (0..last).rev() {
                let factor = if j % 2 == 0 { th } else { th1 };
                v = r[j][i] + factor * v;
            }
            *o = v;
        }
    }
}

/// Outcome of one attempted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attempt {
    /// Scaled error norm (accept when ≤ 1).
    pub err: f64,
    /// Suggested next step size.
    pub h_next: f64,
}

/// The stepper: work buffers and first-same-as-last state for one [`Tableau`].
#[derive(Debug, Clone)]
pub struct RungeKutta<T: Tableau> {
    n: usize,
    c: &'static Coefficients,
    k: Stages,
    ytmp: Vec<f64>,
    /// Proposed new state after `try_step`.
    pub y_new: Vec<f64>,
    /// Dense output of the last accepted step.
    pub dense: Dense,
    /// Whether k_0 holds f(t, y) for the current y (first same as last).
    fsal_valid: bool,
    /// Number of right-hand-side evaluations.
    pub rhs_evals: usize,
    tableau: std::marker::PhantomData<T>,
}

impl<T: Tableau> RungeKutta<T> {
    /// Buffers for an n-dimensional system.
    pub fn new(n: usize) -> Self {
        let c = T::coefficients();
        Self {
            n,
            c,
            k: Stages::new(n, c.stages()),
            ytmp: vec![0.0; n],
            y_new: vec![0.0; n],
            dense: Dense::new(n, 4 + c.dense.len()),
            fsal_valid: false,
            rhs_evals: 0,
            tableau: std::marker::PhantomData,
        }
    }

    /// Forgets the cached derivative (after an event changes the vector field or the state).
    pub fn reset(&mut self) {
        self.fsal_valid = false;
    }

    /// Hairer's initial step-size heuristic (HNW I, §II.4): f(y) becomes the first stage.
    pub fn initial_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        rtol: f64,
        atol: f64,
        h_max: f64,
    ) -> f64 {
        let (k0, rest) = self.k.k.split_at_mut(self.n);
        let h = initial_step(
            f,
            y,
            k0,
            &mut rest[..self.n],
            &mut self.ytmp,
            (rtol, atol, h_max),
            T::ORDER,
        );
        self.rhs_evals += 2;
        self.fsal_valid = true;
        h
    }

    /// Attempts a step of size h from y. On acceptance (err ≤ 1) call [`Self::accept`].
    pub fn try_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        h: f64,
        rtol: f64,
        atol: f64,
    ) -> Attempt {
        if !self.fsal_valid {
            f(y, self.k.get_mut(0));
            self.rhs_evals += 1;
            self.fsal_valid = true;
        }
        for s in 1..T::STAGES {
            self.stage(f, y, h, s);
        }
        for i in 0..self.n {
            self.y_new[i] = y[i] + h * self.k.dot(&self.c.b, i);
        }
        if T::ERROR_USES_FSAL {
            self.fsal_stage(f);
        }
        let mut err = T::error(&self.k, y, &self.y_new, h, rtol, atol);
        if !err.is_finite() || self.y_new.iter().any(|v| !v.is_finite()) {
            err = f64::INFINITY;
        }
        Attempt {
            err,
            h_next: h * step_factor(err, T::ORDER, T::FACTOR),
        }
    }

    /// Accepts the attempted step: f at the new point (unless the attempt has it), the
    /// dense output's extra stages and its coefficients; f at the new point becomes the next
    /// step's first stage.
    pub fn accept<F: FnMut(&[f64], &mut [f64])>(&mut self, f: &mut F, t: f64, y: &[f64], h: f64) {
        if !T::ERROR_USES_FSAL {
            self.fsal_stage(f);
        }
        for s in T::STAGES + 1..self.c.stages() {
            self.stage(f, y, h, s);
        }
        self.build_dense(t, y, h);
        let n = self.n;
        self.k.k.copy_within(T::STAGES * n..(T::STAGES + 1) * n, 0);
    }

    /// k_s = f(y + h Σ_j a[s][j] k_j).
    fn stage<F: FnMut(&[f64], &mut [f64])>(&mut self, f: &mut F, y: &[f64], h: f64, s: usize) {
        for i in 0..self.n {
            self.ytmp[i] = y[i] + h * self.k.dot(&self.c.a[s], i);
        }
        f(&self.ytmp, self.k.get_mut(s));
        self.rhs_evals += 1;
    }

    /// k_STAGES = f(y_new).
    fn fsal_stage<F: FnMut(&[f64], &mut [f64])>(&mut self, f: &mut F) {
        f(&self.y_new, self.k.get_mut(T::STAGES));
        self.rhs_evals += 1;
    }

    /// Hairer's dense-output coefficients of the accepted step.
    fn build_dense(&mut self, t: f64, y: &[f64], h: f64) {
        let d = &mut self.dense;
        d.t0 = t;
        d.h = h;
        let (k0, k_new) = (self.k.get(0), self.k.get(T::STAGES));
        for i in 0..self.n {
            let dy = self.y_new[i] - y[i];
            let bspl = h * k0[i] - dy;
            d.r[0][i] = y[i];
            d.r[1][i] = dy;
            d.r[2][i] = bspl;
            d.r[3][i] = dy - h * k_new[i] - bspl;
            for (l, row) in self.c.dense.iter().enumerate() {
                d.r[4 + l][i] = h * self.k.dot(row, i);
            }
        }
    }
}

/// The standard controller's factor for the next step: 0.9·err^(−1/order) within the
/// pair's bounds, the largest growth for a zero error and 0.2 for a non-finite one.
fn step_factor(err: f64, order: f64, (shrink, grow): (f64, f64)) -> f64 {
    if err == 0.0 {
        grow
    } else if err.is_finite() {
        (0.9 * err.powf(-1.0 / order)).clamp(shrink, grow)
    } else {
        0.2
    }
}

/// Hairer's starting step size for a method of order `order` (HNW I, §II.4): evaluates
/// f(y) into `k0` (which the caller keeps as its first stage) and one Euler probe into `k1`.
fn initial_step<F: FnMut(&[f64], &mut [f64])>(
    f: &mut F,
    y: &[f64],
    k0: &mut [f64],
    k1: &mut [f64],
    ytmp: &mut [f64],
    (rtol, atol, h_max): (f64, f64, f64),
    order: f64,
) -> f64 {
    let n = y.len();
    f(y, k0);
    let sc = |i: usize| atol + rtol * y[i].abs();
    let rms = |v: &dyn Fn(usize) -> f64| {
        ((0..n).map(|i| (v(i) / sc(i)).powi(2)).sum::<f64>() / n as f64).sqrt()
    };
    let d0 = rms(&|i| y[i]);
    let d1 = rms(&|i| k0[i]);
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    }
    .min(h_max);
    for i in 0..n {
        ytmp[i] = y[i] + h0 * k0[i];
    }
    f(ytmp, k1);
    let d2 = rms(&|i| k1[i] - k0[i]) / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / order)
    };
    (100.0 * h0).min(h1).min(h_max)
}

/// Which embedded Runge–Kutta pair integrates the smooth pieces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Dormand–Prince 5(4), 4th-order dense output.
    Dopri5,
    /// Dormand–Prince 8(5,3), 7th-order dense output.
    Dop853,
}
