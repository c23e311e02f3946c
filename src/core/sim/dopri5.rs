//! Dormand–Prince 5(4) with Hairer's 4th-order dense output: the [`Tableau`] that
//! [`RungeKutta`] drives, with its error estimate (which uses f at the new point).

use std::sync::LazyLock;

use super::stepper::{Coefficients, RungeKutta, Stages, Tableau};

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

/// The DOPRI5 pair.
#[derive(Debug, Clone)]
pub struct Dopri5Tableau;

/// The DOPRI5 stepper.
pub type Dopri5 = RungeKutta<Dopri5Tableau>;

static COEFFICIENTS: LazyLock<Coefficients> = LazyLock::new(|| {
    use c::*;
    let b = [A71, 0.0, A73, A74, A75, A76];
    Coefficients {
        a: vec![
            vec![],
            Coefficients::sparse(&[A21]),
            Coefficients::sparse(&[A31, A32]),
            Coefficients::sparse(&[A41, A42, A43]),
            Coefficients::sparse(&[A51, A52, A53, A54]),
            Coefficients::sparse(&[A61, A62, A63, A64, A65]),
            // Stage 7 is f at the new point: its row is b.
            Coefficients::sparse(&b),
        ],
        b: Coefficients::sparse(&b),
        dense: vec![Coefficients::sparse(&[D1, 0.0, D3, D4, D5, D6, D7])],
    }
});

/// The weights of the error estimate y5 − y4, over the stages and f at the new point.
static ERROR: LazyLock<Vec<(usize, f64)>> =
    LazyLock::new(|| Coefficients::sparse(&[c::E1, 0.0, c::E3, c::E4, c::E5, c::E6, c::E7]));

impl Tableau for Dopri5Tableau {
    const ORDER: f64 = 5.0;
    const FACTOR: (f64, f64) = (0.2, 5.0);
    const STAGES: usize = 6;
    const ERROR_USES_FSAL: bool = true;

    fn coefficients() -> &'static Coefficients {
        &COEFFICIENTS
    }

    /// The RMS over components of h Σ e_j k_j scaled by atol + rtol·max(|y|, |y_new|).
    fn error(k: &Stages, y: &[f64], y_new: &[f64], h: f64, rtol: f64, atol: f64) -> f64 {
        let n = y.len();
        let mut err2 = 0.0;
        for i in 0..n {
            let e = h * k.dot(&ERROR, i);
            let sc = atol + rtol * y[i].abs().max(y_new[i].abs());
            err2 += (e / sc).powi(2);
        }
        (err2 / n as f64).sqrt()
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
