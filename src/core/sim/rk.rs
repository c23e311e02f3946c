//! Dormand–Prince 5(4) with Hairer's 4th-order dense output and a PI-free standard step
//! controller. The building block of the event-driven Filippov integrator.

/// Coefficients of DOPRI5 (Hairer, Nørsett & Wanner, "Solving ODEs I", dopri5.f).
mod c {
    pub const A21: f64 = 1.0 / 5.0;
    pub const A31: f64 = 3.0 / 40.0;
    pub const A32: f64 = 9.0 / 40.0;
    pub const A41: f64 = 44.0 / 45.0;
    pub const A42: f64 = -56.0 / 15.0;
    pub const A43: f64 = 32.0 / 9.0;
    pub const A51: f64 = 19372.0 / 6561.0;
    pub const A52: f64 = -25360.0 / 2187.0;
    pub const A53: f64 = 64448.0 / 6561.0;
    pub const A54: f64 = -212.0 / 729.0;
    pub const A61: f64 = 9017.0 / 3168.0;
    pub const A62: f64 = -355.0 / 33.0;
    pub const A63: f64 = 46732.0 / 5247.0;
    pub const A64: f64 = 49.0 / 176.0;
    pub const A65: f64 = -5103.0 / 18656.0;
    pub const A71: f64 = 35.0 / 384.0;
    pub const A73: f64 = 500.0 / 1113.0;
    pub const A74: f64 = 125.0 / 192.0;
    pub const A75: f64 = -2187.0 / 6784.0;
    pub const A76: f64 = 11.0 / 84.0;
    pub const E1: f64 = 71.0 / 57600.0;
    pub const E3: f64 = -71.0 / 16695.0;
    pub const E4: f64 = 71.0 / 1920.0;
    pub const E5: f64 = -17253.0 / 339200.0;
    pub const E6: f64 = 22.0 / 525.0;
    pub const E7: f64 = -1.0 / 40.0;
    pub const D1: f64 = -12715105075.0 / 11282082432.0;
    pub const D3: f64 = 87487479700.0 / 32700410799.0;
    pub const D4: f64 = -10690763975.0 / 1880347072.0;
    pub const D5: f64 = 701980252875.0 / 199316789632.0;
    pub const D6: f64 = -1453857185.0 / 822651844.0;
    pub const D7: f64 = 69997945.0 / 29380423.0;
}

/// Dense output of one accepted step: y(t0 + θh) for θ ∈ [0, 1]. Holds Hairer's
/// coefficients: 5 vectors for DOPRI5 (order 4), 8 for DOP853 (order 7).
#[derive(Debug, Clone)]
pub struct Dense {
    /// Start of the step.
    pub t0: f64,
    /// Step size.
    pub h: f64,
    pub(crate) r: Vec<Vec<f64>>,
}

impl Dense {
    pub(crate) fn new(n: usize, order: usize) -> Self {
        Self {
            t0: 0.0,
            h: 0.0,
            r: vec![vec![0.0; n]; order],
        }
    }

    /// Writes y(t) into `out` (t within the step).
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let th = if self.h == 0.0 {
            0.0
        } else {
            (t - self.t0) / self.h
        };
        let th1 = 1.0 - th;
        let r = &self.r;
        if r.len() == 8 {
            for (i, o) in out.iter_mut().enumerate() {
                let conpar = r[4][i] + th * (r[5][i] + th1 * (r[6][i] + th * r[7][i]));
                *o = r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * conpar)));
            }
        } else {
            for (i, o) in out.iter_mut().enumerate() {
                *o = r[0][i] + th * (r[1][i] + th1 * (r[2][i] + th * (r[3][i] + th1 * r[4][i])));
            }
        }
    }
}

/// Work buffers and FSAL state of the stepper.
#[derive(Debug, Clone)]
pub struct Dopri5 {
    n: usize,
    k: [Vec<f64>; 7],
    ytmp: Vec<f64>,
    /// Proposed new state after `try_step`.
    pub y_new: Vec<f64>,
    /// Dense output of the last accepted step.
    pub dense: Dense,
    /// Whether k[0] holds f(t, y) for the current y (first same as last).
    fsal_valid: bool,
    /// Number of right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// Hairer's starting step size for a method of order `order` (HNW I, §II.4): evaluates
/// f(y) into `k0` (which the caller keeps as its first stage) and one Euler probe into `k1`.
pub(crate) fn initial_step<F: FnMut(&[f64], &mut [f64])>(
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

/// Outcome of one attempted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attempt {
    /// Scaled error norm (accept when ≤ 1).
    pub err: f64,
    /// Suggested next step size.
    pub h_next: f64,
}

impl Dopri5 {
    /// Buffers for an n-dimensional system.
    pub fn new(n: usize) -> Self {
        Self {
            n,
            k: std::array::from_fn(|_| vec![0.0; n]),
            ytmp: vec![0.0; n],
            y_new: vec![0.0; n],
            dense: Dense::new(n, 5),
            fsal_valid: false,
            rhs_evals: 0,
        }
    }

    /// Forgets the cached derivative (after an event changes the vector field or the state).
    pub fn reset(&mut self) {
        self.fsal_valid = false;
    }

    /// Hairer's initial step-size heuristic.
    pub fn initial_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        rtol: f64,
        atol: f64,
        h_max: f64,
    ) -> f64 {
        let [k0, k1, ..] = &mut self.k;
        let h = initial_step(f, y, k0, k1, &mut self.ytmp, (rtol, atol, h_max), 5.0);
        self.rhs_evals += 2;
        self.fsal_valid = true;
        h
    }

    /// Attempts a step of size h from (t, y). On acceptance (err ≤ 1) call [`Self::accept`].
    pub fn try_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        h: f64,
        rtol: f64,
        atol: f64,
    ) -> Attempt {
        use c::*;
        let n = self.n;
        if !self.fsal_valid {
            f(y, &mut self.k[0]);
            self.rhs_evals += 1;
            self.fsal_valid = true;
        }
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let yt = &mut self.ytmp;
        for i in 0..n {
            yt[i] = y[i] + h * A21 * k1[i];
        }
        f(yt, k2);
        for i in 0..n {
            yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        f(yt, k3);
        for i in 0..n {
            yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        f(yt, k4);
        for i in 0..n {
            yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        f(yt, k5);
        for i in 0..n {
            yt[i] =
                y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        f(yt, k6);
        for i in 0..n {
            self.y_new[i] =
                y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        f(&self.y_new, k7);
        self.rhs_evals += 6;
        let mut err2 = 0.0;
        for i in 0..n {
            let e =
                h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = atol + rtol * y[i].abs().max(self.y_new[i].abs());
            err2 += (e / sc).powi(2);
        }
        let mut err = (err2 / n as f64).sqrt();
        if !err.is_finite() || self.y_new.iter().any(|v| !v.is_finite()) {
            err = f64::INFINITY;
        }
        let fac = if err == 0.0 {
            5.0
        } else if err.is_finite() {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        } else {
            0.2
        };
        Attempt {
            err,
            h_next: h * fac,
        }
    }

    /// Accepts the attempted step: builds the dense output and makes k7 the next k1.
    pub fn accept<F: FnMut(&[f64], &mut [f64])>(&mut self, _f: &mut F, t: f64, y: &[f64], h: f64) {
        use c::*;
        let n = self.n;
        let d = &mut self.dense;
        d.t0 = t;
        d.h = h;
        let k = &self.k;
        for i in 0..n {
            let dy = self.y_new[i] - y[i];
            let bspl = h * k[0][i] - dy;
            d.r[0][i] = y[i];
            d.r[1][i] = dy;
            d.r[2][i] = bspl;
            d.r[3][i] = dy - h * k[6][i] - bspl;
            d.r[4][i] = h
                * (D1 * k[0][i]
                    + D3 * k[2][i]
                    + D4 * k[3][i]
                    + D5 * k[4][i]
                    + D6 * k[5][i]
                    + D7 * k[6][i]);
        }
        let (first, rest) = self.k.split_at_mut(1);
        first[0].copy_from_slice(&rest[5]);
    }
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

/// One of the steppers, behind one interface.
#[derive(Debug, Clone)]
pub enum Stepper {
    /// DOPRI5.
    Dopri5(Box<Dopri5>),
    /// DOP853.
    Dop853(Box<super::dop853::Dop853>),
}

impl Stepper {
    /// A stepper of the given kind for an n-dimensional system.
    pub fn new(kind: Integrator, n: usize) -> Self {
        match kind {
            Integrator::Dopri5 => Stepper::Dopri5(Box::new(Dopri5::new(n))),
            Integrator::Dop853 => Stepper::Dop853(Box::new(super::dop853::Dop853::new(n))),
        }
    }

    /// See [`Dopri5::initial_step`].
    pub fn initial_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        rtol: f64,
        atol: f64,
        h_max: f64,
    ) -> f64 {
        match self {
            Stepper::Dopri5(s) => s.initial_step(f, y, rtol, atol, h_max),
            Stepper::Dop853(s) => s.initial_step(f, y, rtol, atol, h_max),
        }
    }

    /// See [`Dopri5::try_step`].
    pub fn try_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        h: f64,
        rtol: f64,
        atol: f64,
    ) -> Attempt {
        match self {
            Stepper::Dopri5(s) => s.try_step(f, y, h, rtol, atol),
            Stepper::Dop853(s) => s.try_step(f, y, h, rtol, atol),
        }
    }

    /// See [`Dopri5::accept`].
    pub fn accept<F: FnMut(&[f64], &mut [f64])>(&mut self, f: &mut F, t: f64, y: &[f64], h: f64) {
        match self {
            Stepper::Dopri5(s) => s.accept(f, t, y, h),
            Stepper::Dop853(s) => s.accept(f, t, y, h),
        }
    }

    /// Forgets the cached derivative.
    pub fn reset(&mut self) {
        match self {
            Stepper::Dopri5(s) => s.reset(),
            Stepper::Dop853(s) => s.reset(),
        }
    }

    /// The proposed new state of the last attempt.
    pub fn y_new(&self) -> &[f64] {
        match self {
            Stepper::Dopri5(s) => &s.y_new,
            Stepper::Dop853(s) => &s.y_new,
        }
    }

    /// Dense output of the last accepted step.
    pub fn dense(&self) -> &Dense {
        match self {
            Stepper::Dopri5(s) => &s.dense,
            Stepper::Dop853(s) => &s.dense,
        }
    }

    /// Right-hand-side evaluations so far.
    pub fn rhs_evals(&self) -> usize {
        match self {
            Stepper::Dopri5(s) => s.rhs_evals,
            Stepper::Dop853(s) => s.rhs_evals,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_decay_to_tolerance_with_dense_output() {
        // y' = -y, y(0) = 1: y(t) = e^{-t}.
        let mut f = |y: &[f64], dy: &mut [f64]| dy[0] = -y[0];
        let mut rk = Dopri5::new(1);
        let (rtol, atol) = (1e-10, 1e-14);
        let mut y = vec![1.0];
        let mut t = 0.0;
        let mut h = rk.initial_step(&mut f, &y, rtol, atol, 1.0);
        let mut max_dense_err: f64 = 0.0;
        while t < 2.0 {
            h = h.min(2.0 - t);
            let a = rk.try_step(&mut f, &y, h, rtol, atol);
            if a.err <= 1.0 {
                rk.accept(&mut f, t, &y, h);
                let mut out = [0.0];
                rk.dense.eval(t + 0.37 * h, &mut out);
                max_dense_err = max_dense_err.max((out[0] - (-(t + 0.37 * h)).exp()).abs());
                t += h;
                y.copy_from_slice(&rk.y_new);
            }
            h = a.h_next;
        }
        assert!((y[0] - (-2.0f64).exp()).abs() < 1e-9);
        assert!(max_dense_err < 1e-9, "{max_dense_err}");
    }
}
