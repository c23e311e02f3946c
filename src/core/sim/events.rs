//! Events of the Filippov simulator: the event functions of each mode (H in S±, σ± while
//! sliding), their location on the dense output by Illinois regula falsi, and the mode
//! that σ± decide at a point of Σ.

use super::Mode;
use super::fields::Fields;
use super::stepper::Dense;
use crate::core::model::sigma_pm::{self, OnSigma};

/// Event detection on the dense output of accepted steps, with the event functions' values
/// at the step's start carried over from the previous step's end where they are the same.
pub(super) struct Tracker {
    start: [f64; 2],
    end: [f64; 2],
    mid: [f64; 2],
    start_valid: bool,
}

impl Tracker {
    pub(super) fn new() -> Self {
        Self {
            start: [0.0; 2],
            end: [0.0; 2],
            mid: [0.0; 2],
            start_valid: false,
        }
    }

    /// The first event in the step [t, t + h] from x to `x_new`, as (time, event function).
    /// The start is on the correct side by construction (also right after an event); the
    /// end is always checked, and the midpoint too when the step moves an event function
    /// by more than half its distance to zero, which is where a double crossing inside one
    /// step can hide.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn locate_event(
        &mut self,
        fields: &mut Fields<'_>,
        dense: &Dense,
        mode: Mode,
        (t, h): (f64, f64),
        x: &[f64],
        x_new: &[f64],
        buf: &mut [f64],
    ) -> Option<(f64, usize)> {
        let nev = n_event_fns(mode);
        if nev == 0 {
            return None;
        }
        if !self.start_valid {
            event_values(fields, mode, x, &mut self.start);
        }
        event_values(fields, mode, x_new, &mut self.end);
        let mut event: Option<(f64, usize)> = None;
        let mut mid_done = false;
        for k in 0..nev {
            let (start, end) = (self.start[k], self.end[k]);
            let e_wrong = wrong_side(mode, k, end);
            let near = start.abs().min(end.abs()) < 2.0 * (end - start).abs();
            let m_wrong = if !e_wrong && near {
                if !mid_done {
                    dense.eval(t + 0.5 * h, buf);
                    event_values(fields, mode, buf, &mut self.mid);
                    mid_done = true;
                }
                wrong_side(mode, k, self.mid[k])
            } else {
                false
            };
            if !(m_wrong || e_wrong) {
                continue;
            }
            let hi = if m_wrong { t + 0.5 * h } else { t + h };
            let te = locate(fields, dense, mode, k, t, hi, buf);
            if event.is_none_or(|(tb, _)| te < tb) {
                event = Some((te, k));
            }
        }
        event
    }

    /// After a step: when it ended at x_new in the same mode without an event, the values
    /// at its end are those at the next start; otherwise they are computed again.
    pub(super) fn carry_over(&mut self, same_start: bool) {
        if same_start {
            std::mem::swap(&mut self.start, &mut self.end);
        }
        self.start_valid = same_start;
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
/// The tolerance is relative to `scale` (the caller's max(|σ⁺|, |σ⁻|)): the state was just
/// located on Σ by root finding and projected, so a σ within rounding of zero is tangent
/// and the run slides rather than crossing on noise.
pub(super) fn mode_on_sigma(sp: f64, sm: f64, scale: f64) -> Option<Mode> {
    match sigma_pm::classify(sp, sm, 1e-12 * scale.max(1e-300)) {
        OnSigma::CrossesToPlus => Some(Mode::Plus),
        OnSigma::CrossesToMinus => Some(Mode::Minus),
        OnSigma::AttractiveSliding => Some(Mode::Sliding),
        OnSigma::RepulsiveSliding => None,
    }
}

/// Finds the first time in [lo, hi] where event function k crosses to the wrong side,
/// by Illinois regula falsi on the dense output. `lo` is on the correct side.
fn locate(
    fields: &mut Fields<'_>,
    dense: &Dense,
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
