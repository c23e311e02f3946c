//! DOP853: the Dormand–Prince 8(5,3) pair with its 7th-order dense output, after Hairer,
//! Nørsett & Wanner, "Solving ODEs I", §II.10 and their `dop853.f`. The coefficients are the
//! published ones (taken from the `differential-equations` crate's tableau); the error norm
//! (the 5th- and 3rd-order estimates combined as in `dop853.f`) is this [`Tableau`]'s, the
//! stepper and the dense output are [`RungeKutta`]'s.

use std::sync::LazyLock;

use differential_equations::tableau::ButcherTableau;

use super::stepper::{Coefficients, Row, RungeKutta, Stages, Tableau};

/// Stages of the method (12) plus f at the new point (1) plus 3 for the dense output.
const STAGES: usize = 12;
const DENSE_STAGES: usize = 16;

/// The DOP853 pair.
#[derive(Debug, Clone)]
pub struct Dop853Tableau;

/// The DOP853 stepper.
pub type Dop853 = RungeKutta<Dop853Tableau>;

/// The coefficients, and the weights of the 5th-order (`er`) and 3rd-order (`bh`) estimates.
struct Published {
    coefficients: Coefficients,
    er: Row,
    bh: Row,
}

static PUBLISHED: LazyLock<Published> = LazyLock::new(|| {
    let t = ButcherTableau::<f64, STAGES, DENSE_STAGES>::dop853();
    let bi =
        t.bi.expect("the DOP853 tableau has dense-output coefficients");
    Published {
        coefficients: Coefficients {
            a: (0..DENSE_STAGES)
                .map(|s| Coefficients::sparse(&t.a[s][..s]))
                .collect(),
            b: Coefficients::sparse(&t.b),
            dense: bi[4..8].iter().map(|d| Coefficients::sparse(d)).collect(),
        },
        er: Coefficients::sparse(
            &t.er
                .expect("the DOP853 tableau has the 5th-order error weights"),
        ),
        bh: Coefficients::sparse(&t.bh.expect("the DOP853 tableau has the 3rd-order weights")),
    }
});

impl Tableau for Dop853Tableau {
    const ORDER: f64 = 8.0;
    const FACTOR: (f64, f64) = (1.0 / 3.0, 6.0);
    const STAGES: usize = STAGES;
    const ERROR_USES_FSAL: bool = false;

    fn coefficients() -> &'static Coefficients {
        &PUBLISHED.coefficients
    }

    /// `dop853.f`'s norm: |h| E5² / sqrt(n (E5² + 0.01 E3²)), with E5 and E3 the scaled
    /// 2-norms of the 5th- and 3rd-order estimates.
    fn error(k: &Stages, y: &[f64], y_new: &[f64], h: f64, rtol: f64, atol: f64) -> f64 {
        let n = y.len();
        let p = &*PUBLISHED;
        let (mut err, mut err2) = (0.0, 0.0);
        for i in 0..n {
            let incr = k.dot(&p.coefficients.b, i);
            let e5 = k.dot(&p.er, i);
            let e3 = k.dot(&p.bh, i);
            let sk = atol + rtol * y[i].abs().max(y_new[i].abs());
            err += (e5 / sk).powi(2);
            err2 += ((incr - e3) / sk).powi(2);
        }
        let mut deno = err + 0.01 * err2;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * err * (1.0 / (n as f64 * deno)).sqrt()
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
