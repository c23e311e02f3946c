//! DOP853: the Dormand–Prince 8(5,3) pair with its 7th-order dense output, after Hairer,
//! Nørsett & Wanner, "Solving ODEs I", §II.10 and their `dop853.f`. The coefficients are the
//! published ones (taken from the `differential-equations` crate's tableau); the stepper, the
//! error norm (the 5th- and 3rd-order estimates combined as in `dop853.f`) and the dense output
//! are ours, with the same interface as [`super::rk::Dopri5`].

use differential_equations::tableau::ButcherTableau;

use super::rk::{Attempt, Dense};

/// Stages of the method (12) plus f at the new point (1) plus 3 for the dense output.
const STAGES: usize = 12;
const DENSE_STAGES: usize = 16;

/// The DOP853 stepper.
#[derive(Debug, Clone)]
pub struct Dop853 {
    n: usize,
    b: [f64; STAGES],
    bh: [f64; STAGES],
    er: [f64; STAGES],
    /// Non-zero a[s][j] per stage s, as (j, a).
    a_nz: Vec<Vec<(usize, f64)>>,
    /// Non-zero dense-output weights per row, as (j, d).
    d_nz: [Vec<(usize, f64)>; 4],
    /// Stage derivatives, stage-major: k[s·n + i].
    k: Vec<f64>,
    ytmp: Vec<f64>,
    /// Proposed new state after `try_step`.
    pub y_new: Vec<f64>,
    /// Dense output of the last accepted step.
    pub dense: Dense,
    fsal_valid: bool,
    /// Number of right-hand-side evaluations.
    pub rhs_evals: usize,
}

impl Dop853 {
    /// Buffers for an n-dimensional system.
    pub fn new(n: usize) -> Self {
        let t = ButcherTableau::<f64, STAGES, DENSE_STAGES>::dop853();
        let bi =
            t.bi.expect("the DOP853 tableau has dense-output coefficients");
        let d = [bi[4], bi[5], bi[6], bi[7]];
        let nz = |row: &[f64]| {
            row.iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(j, v)| (j, *v))
                .collect::<Vec<_>>()
        };
        let a_nz = (0..DENSE_STAGES).map(|s| nz(&t.a[s][..s])).collect();
        let d_nz = [nz(&d[0]), nz(&d[1]), nz(&d[2]), nz(&d[3])];
        Self {
            n,
            b: t.b,
            bh: t.bh.expect("the DOP853 tableau has the 3rd-order weights"),
            er: t
                .er
                .expect("the DOP853 tableau has the 5th-order error weights"),
            a_nz,
            d_nz,
            k: vec![0.0; n * DENSE_STAGES],
            ytmp: vec![0.0; n],
            y_new: vec![0.0; n],
            dense: Dense::new(n, 8),
            fsal_valid: false,
            rhs_evals: 0,
        }
    }

    /// Forgets the cached derivative (after an event).
    pub fn reset(&mut self) {
        self.fsal_valid = false;
    }

    /// Hairer's initial step-size heuristic for order 8.
    pub fn initial_step<F: FnMut(&[f64], &mut [f64])>(
        &mut self,
        f: &mut F,
        y: &[f64],
        rtol: f64,
        atol: f64,
        h_max: f64,
    ) -> f64 {
        let n = self.n;
        let (k0, rest) = self.k.split_at_mut(n);
        let h = super::rk::initial_step(
            f,
            y,
            k0,
            &mut rest[..n],
            &mut self.ytmp,
            (rtol, atol, h_max),
            8.0,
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
        let n = self.n;
        if !self.fsal_valid {
            f(y, &mut self.k[..n]);
            self.rhs_evals += 1;
            self.fsal_valid = true;
        }
        for s in 1..STAGES {
            self.stage_state(y, h, s);
            f(&self.ytmp, &mut self.k[s * n..(s + 1) * n]);
        }
        self.rhs_evals += STAGES - 1;
        let (mut err, mut err2) = (0.0, 0.0);
        for i in 0..n {
            let mut incr = 0.0;
            let mut e5 = 0.0;
            let mut e3 = 0.0;
            for j in 0..STAGES {
                let kj = self.k[j * n + i];
                incr += self.b[j] * kj;
                e5 += self.er[j] * kj;
                e3 += self.bh[j] * kj;
            }
            self.y_new[i] = y[i] + h * incr;
            let sk = atol + rtol * y[i].abs().max(self.y_new[i].abs());
            err += (e5 / sk).powi(2);
            err2 += ((incr - e3) / sk).powi(2);
        }
        let mut deno = err + 0.01 * err2;
        if deno <= 0.0 {
            deno = 1.0;
        }
        let mut e = h.abs() * err * (1.0 / (n as f64 * deno)).sqrt();
        if !e.is_finite() || self.y_new.iter().any(|v| !v.is_finite()) {
            e = f64::INFINITY;
        }
        let fac = if e == 0.0 {
            6.0
        } else if e.is_finite() {
            (0.9 * e.powf(-1.0 / 8.0)).clamp(1.0 / 3.0, 6.0)
        } else {
            0.2
        };
        Attempt {
            err: e,
            h_next: h * fac,
        }
    }

    /// ytmp = y + h Σ_j a[s][j] k_j over the non-zero coefficients.
    fn stage_state(&mut self, y: &[f64], h: f64, s: usize) {
        let n = self.n;
        for i in 0..n {
            let mut acc = 0.0;
            for &(j, a) in &self.a_nz[s] {
                acc += a * self.k[j * n + i];
            }
            self.ytmp[i] = y[i] + h * acc;
        }
    }

    /// Accepts the attempted step: f at the new point (FSAL), the three extra stages and the
    /// 7th-order dense output.
    pub fn accept<F: FnMut(&[f64], &mut [f64])>(&mut self, f: &mut F, t: f64, y: &[f64], h: f64) {
        let n = self.n;
        f(&self.y_new, &mut self.k[STAGES * n..(STAGES + 1) * n]);
        for s in STAGES + 1..DENSE_STAGES {
            self.stage_state(y, h, s);
            f(&self.ytmp, &mut self.k[s * n..(s + 1) * n]);
        }
        self.rhs_evals += 1 + DENSE_STAGES - STAGES - 1;
        let dn = &mut self.dense;
        dn.t0 = t;
        dn.h = h;
        for i in 0..n {
            let ydiff = self.y_new[i] - y[i];
            let bspl = h * self.k[i] - ydiff;
            dn.r[0][i] = y[i];
            dn.r[1][i] = ydiff;
            dn.r[2][i] = bspl;
            dn.r[3][i] = ydiff - h * self.k[STAGES * n + i] - bspl;
            for (row, d) in self.d_nz.iter().enumerate() {
                let mut acc = 0.0;
                for &(j, dj) in d {
                    acc += dj * self.k[j * n + i];
                }
                dn.r[4 + row][i] = h * acc;
            }
        }
        // FSAL: f at the new point is the next step's first stage.
        self.k.copy_within(STAGES * n..(STAGES + 1) * n, 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_to_high_accuracy_with_7th_order_dense_output() {
        // y'' = -y: (cos t, -sin t).
        let mut f = |y: &[f64], dy: &mut [f64]| {
            dy[0] = y[1];
            dy[1] = -y[0];
        };
        let mut rk = Dop853::new(2);
        let (rtol, atol) = (1e-11, 1e-14);
        let mut y = vec![1.0, 0.0];
        let mut t = 0.0;
        let mut h = rk.initial_step(&mut f, &y, rtol, atol, 1.0);
        let mut max_dense: f64 = 0.0;
        let mut steps = 0;
        while t < 10.0 {
            h = h.min(10.0 - t);
            let a = rk.try_step(&mut f, &y, h, rtol, atol);
            if a.err <= 1.0 {
                rk.accept(&mut f, t, &y, h);
                for th in [0.13, 0.5, 0.91] {
                    let mut out = [0.0; 2];
                    rk.dense.eval(t + th * h, &mut out);
                    max_dense = max_dense.max((out[0] - (t + th * h).cos()).abs());
                }
                t += h;
                y.copy_from_slice(&rk.y_new);
                steps += 1;
            }
            h = a.h_next;
        }
        assert!(
            (y[0] - 10.0f64.cos()).abs() < 1e-9,
            "{}",
            y[0] - 10.0f64.cos()
        );
        assert!(max_dense < 1e-9, "dense output error {max_dense}");
        assert!(
            steps < 200,
            "{steps} steps: the 8th-order method should need few"
        );
    }
}
