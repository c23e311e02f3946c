//! The pieces of the Filippov system the simulator evaluates: F±, the sliding combination,
//! the regularised blend, σ± = ∇H·F± and the projection onto Σ.

use super::{Method, Mode, transition};
use crate::core::model::sigma_pm;
use crate::core::model::system::{Evaluator, Field, System};

/// The fields of the Filippov system at single points, time-reversed when integrating
/// backward, with their scratch buffers.
pub(super) struct Fields<'a> {
    pub(super) ev: Evaluator<'a>,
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
    pub(super) fn new(sys: &'a System, backward: bool) -> Self {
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
    pub(super) fn sigmas(&mut self, x: &[f64]) -> (f64, f64) {
        self.both(x);
        self.ev.grad_h(x, &mut self.grad);
        sigma_pm::sigmas(&self.grad, &self.fp, &self.fm)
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
    pub(super) fn rhs(
        &mut self,
        mode: Mode,
        method: Method,
        x: &[f64],
        dx: &mut [f64],
        u: &mut [f64],
    ) {
        match (mode, method) {
            (Mode::Plus, _) => self.field(Field::Plus, x, dx, u),
            (Mode::Minus, _) => self.field(Field::Minus, x, dx, u),
            (Mode::Sliding, _) => {
                let (sp, sm) = self.sigmas(x);
                let den = sm - sp;
                let alpha = if den.abs() > 0.0 { sm / den } else { 0.5 };
                self.blend((alpha, 1.0 - alpha), dx, u);
            }
            (Mode::Smooth, Method::OpenLoop) => self.field(Field::Open, x, dx, u),
            (Mode::Smooth, Method::Continuous) => self.field(Field::Continuous, x, dx, u),
            (Mode::Smooth, Method::Regularized { eps }) => {
                let h = self.ev.h_value(x);
                let phi = transition(h / eps);
                self.both(x);
                self.blend((0.5 * (1.0 + phi), 0.5 * (1.0 - phi)), dx, u);
            }
            (Mode::Smooth, Method::Filippov) => self.field(Field::Minus, x, dx, u),
        }
    }

    /// dx = wp F⁺ + wm F⁻ and u = wp u⁺ + wm u⁻ from the buffers (the Filippov combination
    /// while sliding, the regularised blend).
    fn blend(&self, (wp, wm): (f64, f64), dx: &mut [f64], u: &mut [f64]) {
        for i in 0..self.n {
            dx[i] = wp * self.fp[i] + wm * self.fm[i];
        }
        for k in 0..self.m {
            u[k] = wp * self.up[k] + wm * self.um[k];
        }
    }

    /// The input u of a mode at x (the field only where u depends on it).
    pub(super) fn input(
        &mut self,
        mode: Mode,
        method: Method,
        x: &[f64],
        dx: &mut [f64],
        u: &mut [f64],
    ) {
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
    pub(super) fn project(&mut self, x: &mut [f64]) {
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
