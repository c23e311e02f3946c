//! Interval arithmetic with outward rounding over the expression DAG.
//!
//! Every operation returns an interval that contains the exact result for every point of its
//! operands: the floating-point bounds are pushed outwards with `f64::next_down`/`next_up`
//! (one ulp covers round-to-nearest for + − × ÷ √), transcendental functions get a few ulps
//! more (libm is not correctly rounded), and integer powers a relative margin that grows
//! with the exponent. + − × ÷ √ are rounded exactly in the outward direction: the rounding
//! error is computed (TwoSum, FMA) and the bound moves by an ulp only when the result was
//! inexact, so exact zeros stay exact (which is what lets condition 3 be proved with no slack).
//!
//! Every value carries a [`Decoration`] (the IEEE 1788 idea, reduced to what the certificate
//! needs): whether the function is defined on the whole box, and whether it is continuous
//! there. A division by an interval containing 0, the logarithm or square root of a
//! possibly negative number, a real power of a possibly non-positive base, a pole of tan, a
//! non-finite constant: *undefined*, and the value is the whole line from there up (never
//! laundered into a bounded set by an outer abs, sin or exp). `sign` and `step` whose
//! argument may be 0, and `atan2` on a box that may meet its cut {x ≤ 0, y = 0}: *defined*
//! but possibly discontinuous. Pure Rust, so it builds for wasm32 (unlike inari).
//!
//! - `mod.rs` — [`Interval`], [`Decoration`] and the operations on intervals;
//! - `rounding` — the outward rounding of one float operation (exact errors, ulp margins);
//! - `program` — [`IntervalProgram`], graph outputs evaluated over boxes.

use crate::core::expr::{Bin, Un};

mod program;
mod rounding;

pub use program::{IntervalProgram, Registers};
use rounding::{
    EXACT_RESIDUAL_MIN, TRANSCENDENTAL_ULPS, add_dir, directed, div_dir, down, down_n, mul_both,
    pow_dir, up, up_n,
};

/// A closed interval [lo, hi]; the whole line is (−∞, ∞).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// What is known of a function on a box, from weakest to strongest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Decoration {
    /// It may be undefined somewhere on the box: its enclosure is the whole line.
    Undefined,
    /// Defined everywhere on the box, but it may jump there (sign, step, atan2's cut).
    Defined,
    /// Defined and continuous on the box.
    Continuous,
}

impl Interval {
    /// The whole real line (what an undefined operation returns).
    pub const ENTIRE: Self = Self {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// [lo, hi]; NaN bounds become infinite so the interval stays an enclosure.
    pub fn new(lo: f64, hi: f64) -> Self {
        let lo = if lo.is_nan() { f64::NEG_INFINITY } else { lo };
        let hi = if hi.is_nan() { f64::INFINITY } else { hi };
        if lo > hi {
            return Self::ENTIRE;
        }
        Self { lo, hi }
    }

    /// The degenerate interval [v, v].
    pub fn point(v: f64) -> Self {
        Self::new(v, v)
    }

    /// hi − lo (rounded up).
    pub fn width(self) -> f64 {
        up(self.hi - self.lo)
    }

    /// The midpoint (a float inside the interval).
    pub fn mid(self) -> f64 {
        if self.lo.is_finite() && self.hi.is_finite() {
            (0.5 * self.lo + 0.5 * self.hi).clamp(self.lo, self.hi)
        } else if self.lo.is_finite() {
            self.lo
        } else if self.hi.is_finite() {
            self.hi
        } else {
            0.0
        }
    }

    /// Whether `v` lies in the interval.
    pub fn contains(self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }

    /// Whether both bounds are finite.
    pub(crate) fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// The intersection, or None when it is empty.
    pub fn intersect(self, o: Self) -> Option<Self> {
        let lo = self.lo.max(o.lo);
        let hi = self.hi.min(o.hi);
        (lo <= hi).then_some(Self { lo, hi })
    }

    /// The smallest interval holding both.
    pub(crate) fn hull(self, o: Self) -> Self {
        Self {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }

    fn is_zero(self) -> bool {
        self.lo == 0.0 && self.hi == 0.0
    }

    /// |a|
    pub fn abs(self) -> Self {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Self {
                lo: 0.0,
                hi: (-self.lo).max(self.hi),
            }
        }
    }

    /// a^k for an integer k.
    pub fn powi(self, k: i32) -> Self {
        if k == 0 {
            return Self::point(1.0);
        }
        if k < 0 {
            return match k.checked_neg() {
                Some(m) => Self::point(1.0) / self.powi(m),
                None => Self::ENTIRE,
            };
        }
        if k == 1 {
            return self;
        }
        let pw = |v: f64, toward_down: bool| pow_dir(v, k, toward_down);
        if k % 2 == 0 {
            let a = self.abs();
            Self::new(pw(a.lo, true).max(0.0), pw(a.hi, false))
        } else {
            Self::new(pw(self.lo, true), pw(self.hi, false))
        }
    }

    /// √a, with the negative part cut off (the whole line when a < 0 everywhere).
    pub fn sqrt(self) -> Self {
        if self.hi < 0.0 {
            return Self::ENTIRE;
        }
        if self.lo < 0.0 {
            // Part of the box is outside the domain: the expression is undefined there.
            return Self::ENTIRE;
        }
        let root = |v: f64, toward_down: bool| {
            let r = v.sqrt();
            // Below ~2⁻⁹⁶⁰ the residual v − r² underflows: widen instead.
            if !r.is_finite() || v < EXACT_RESIDUAL_MIN {
                return if toward_down { down(r) } else { up(r) };
            }
            // v − r² exactly: positive when r is below √v.
            directed(r, (-r).mul_add(r, v), toward_down)
        };
        Self::new(root(self.lo, true).max(0.0), root(self.hi, false))
    }

    fn monotone(self, f: fn(f64) -> f64) -> Self {
        Self::new(
            down_n(f(self.lo), TRANSCENDENTAL_ULPS),
            up_n(f(self.hi), TRANSCENDENTAL_ULPS),
        )
    }

    /// e^a
    pub fn exp(self) -> Self {
        let r = self.monotone(f64::exp);
        Self::new(r.lo.max(0.0), r.hi)
    }

    /// ln a (the whole line when a is not positive everywhere).
    pub fn ln(self) -> Self {
        if self.lo <= 0.0 {
            return Self::ENTIRE;
        }
        self.monotone(f64::ln)
    }

    /// sin a (extrema at π/2 + k π)
    pub fn sin(self) -> Self {
        self.periodic(f64::sin, std::f64::consts::FRAC_PI_2)
    }

    /// cos a (extrema at k π)
    pub fn cos(self) -> Self {
        self.periodic(f64::cos, 0.0)
    }

    /// sin or cos: the values at the ends, widened, plus ±1 for every extremum
    /// `offset + k π` inside (maxima for even k, minima for odd k).
    fn periodic(self, f: fn(f64) -> f64, offset: f64) -> Self {
        use std::f64::consts::PI;
        let unit = Self::new(-1.0, 1.0);
        // Beyond 2⁵⁰ the multiples of π are not resolved by doubles (and k would overflow).
        if !self.is_bounded() || self.width() >= 2.0 * PI || self.lo.abs().max(self.hi.abs()) > 1e15
        {
            return unit;
        }
        let (a, b) = (f(self.lo), f(self.hi));
        let mut rlo = a.min(b);
        let mut rhi = a.max(b);
        // The float k π + offset may be off by a few ulps: count an extremum that is
        // within a small slack of the interval as inside.
        let k0 = ((self.lo - offset) / PI).floor() as i64 - 1;
        let k1 = ((self.hi - offset) / PI).ceil() as i64 + 1;
        for k in k0..=k1 {
            let x = offset + k as f64 * PI;
            let slack = 8.0 * f64::EPSILON * x.abs().max(1.0);
            if x + slack >= self.lo && x - slack <= self.hi {
                if k.rem_euclid(2) == 0 {
                    rhi = 1.0;
                } else {
                    rlo = -1.0;
                }
            }
        }
        Self::new(
            down_n(rlo, TRANSCENDENTAL_ULPS).max(-1.0),
            up_n(rhi, TRANSCENDENTAL_ULPS).min(1.0),
        )
    }

    /// tan a (the whole line when a pole is inside).
    pub fn tan(self) -> Self {
        use std::f64::consts::PI;
        if !self.is_bounded() || self.width() >= PI || self.lo.abs().max(self.hi.abs()) > 1e15 {
            return Self::ENTIRE;
        }
        // Poles at π/2 + k π.
        let k_lo = ((self.lo - PI / 2.0) / PI).floor();
        let k_hi = ((self.hi - PI / 2.0) / PI).floor();
        if k_lo != k_hi {
            return Self::ENTIRE;
        }
        let pole = PI / 2.0 + k_lo * PI;
        let slack = 8.0 * f64::EPSILON * pole.abs().max(1.0);
        if (self.lo - pole).abs() < slack || (self.hi - pole - PI).abs() < slack {
            return Self::ENTIRE;
        }
        self.monotone(f64::tan)
    }

    /// sign a ∈ {−1, 0, 1}; [−1, 1] whenever a may be 0 — also at a point a = 0, where sign
    /// (as abs's derivative) stands for Clarke's gradient [−1, 1] of |·|.
    pub fn sign(self) -> Self {
        if self.lo > 0.0 {
            Self::point(1.0)
        } else if self.hi < 0.0 {
            Self::point(-1.0)
        } else {
            Self::new(-1.0, 1.0)
        }
    }

    /// Heaviside step ∈ {0, ½, 1}; [0, 1] whenever a may be 0 (Clarke's hull of min/max/sat
    /// derivatives at a tie, even at a point).
    pub fn step(self) -> Self {
        if self.lo > 0.0 {
            Self::point(1.0)
        } else if self.hi < 0.0 {
            Self::point(0.0)
        } else {
            Self::new(0.0, 1.0)
        }
    }

    /// clamp(a, −1, 1)
    pub fn sat(self) -> Self {
        Self::new(self.lo.clamp(-1.0, 1.0), self.hi.clamp(-1.0, 1.0))
    }

    /// cosh a (minimum 1 at 0)
    pub fn cosh(self) -> Self {
        let a = self.abs();
        let r = a.monotone(f64::cosh);
        Self::new(r.lo.max(1.0), r.hi)
    }

    /// min(a, b)
    pub fn min(self, o: Self) -> Self {
        Self::new(self.lo.min(o.lo), self.hi.min(o.hi))
    }

    /// max(a, b)
    pub fn max(self, o: Self) -> Self {
        Self::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }

    /// a^b with a real exponent, as exp(b ln a) (a > 0), or an integer power when b is a
    /// point integer.
    pub fn pow(self, o: Self) -> Self {
        if o.lo == o.hi && o.lo.fract() == 0.0 && o.lo.abs() < 1e6 {
            return self.powi(o.lo as i32);
        }
        if self.lo == 0.0 && self.hi == 0.0 && o.lo > 0.0 {
            return Self::point(0.0);
        }
        if self.lo > 0.0 {
            return (o * self.ln()).exp();
        }
        if self.lo >= 0.0 && o.lo > 0.0 {
            // a ∈ [0, hi] with a positive exponent: a^b ∈ [0, max over b of hi^b].
            if self.hi == 0.0 {
                return Self::point(0.0);
            }
            let top = (o * Self::point(self.hi).ln()).exp();
            return Self::new(0.0, top.hi);
        }
        // A real power of a base that may be ≤ 0 is undefined there.
        Self::ENTIRE
    }

    /// atan2(a, b) (y = a, x = b): atan(y/x) for x > 0, ±π/2 − atan(x/y) for y ≷ 0, and
    /// [−π, π] on a box that may meet the cut {x ≤ 0, y = 0}.
    pub fn atan2(self, o: Self) -> Self {
        use std::f64::consts::{FRAC_PI_2, PI};
        if o.lo > 0.0 {
            // atan2(y, x) = atan(y / x) for x > 0.
            return (self / o).unary(Un::Atan);
        }
        let half_pi = Self::new(down(FRAC_PI_2), up(FRAC_PI_2));
        if self.lo > 0.0 {
            return half_pi - (o / self).unary(Un::Atan);
        }
        if self.hi < 0.0 {
            return -half_pi - (o / self).unary(Un::Atan);
        }
        let pi = up(PI);
        Self::new(-pi, pi)
    }

    /// Whether 0 is outside the interval.
    pub(crate) fn excludes_zero(self) -> bool {
        self.lo > 0.0 || self.hi < 0.0
    }

    /// A unary function of the expression language.
    pub fn unary(self, op: Un) -> Self {
        match op {
            Un::Neg => -self,
            Un::Sin => self.sin(),
            Un::Cos => self.cos(),
            Un::Tan => self.tan(),
            Un::Exp => self.exp(),
            Un::Ln => self.ln(),
            Un::Sqrt => self.sqrt(),
            Un::Abs => self.abs(),
            Un::Sign => self.sign(),
            Un::Tanh => {
                let r = self.monotone(f64::tanh);
                Self::new(r.lo.max(-1.0), r.hi.min(1.0))
            }
            Un::Sinh => self.monotone(f64::sinh),
            Un::Cosh => self.cosh(),
            Un::Atan => {
                let r = self.monotone(f64::atan);
                let h = up(std::f64::consts::FRAC_PI_2);
                Self::new(r.lo.max(-h), r.hi.min(h))
            }
            Un::Sat => self.sat(),
            Un::Step => self.step(),
        }
    }

    /// A binary function of the expression language.
    pub fn binary(self, op: Bin, o: Self) -> Self {
        match op {
            Bin::Add => self + o,
            Bin::Sub => self - o,
            Bin::Mul => self * o,
            Bin::Div => self / o,
            Bin::Pow => self.pow(o),
            Bin::Atan2 => self.atan2(o),
            Bin::Min => self.min(o),
            Bin::Max => self.max(o),
        }
    }
}

/// The decoration an operation itself gives on its operands' box (the result's is the
/// weakest of this and its operands').
fn unary_decoration(op: Un, a: Interval, value: Interval) -> Decoration {
    match op {
        Un::Ln if a.lo <= 0.0 => Decoration::Undefined,
        Un::Sqrt if a.lo < 0.0 => Decoration::Undefined,
        Un::Tan if !value.is_bounded() => Decoration::Undefined,
        Un::Sign | Un::Step if !a.excludes_zero() => Decoration::Defined,
        _ => Decoration::Continuous,
    }
}

fn binary_decoration(op: Bin, a: Interval, b: Interval) -> Decoration {
    match op {
        Bin::Div if !b.excludes_zero() => Decoration::Undefined,
        Bin::Pow => {
            let integer = b.lo == b.hi && b.lo.fract() == 0.0 && b.lo.abs() < 1e6;
            let ok = if integer {
                b.lo >= 0.0 || a.excludes_zero()
            } else {
                a.lo > 0.0 || (a.lo >= 0.0 && b.lo > 0.0)
            };
            if ok {
                Decoration::Continuous
            } else {
                Decoration::Undefined
            }
        }
        // The cut of atan2(y, x) is {x ≤ 0, y = 0}.
        Bin::Atan2 if !(b.lo > 0.0 || a.excludes_zero()) => Decoration::Defined,
        _ => Decoration::Continuous,
    }
}

impl std::ops::Add for Interval {
    type Output = Self;
    /// a + b
    fn add(self, o: Self) -> Self {
        Self::new(add_dir(self.lo, o.lo, true), add_dir(self.hi, o.hi, false))
    }
}

impl std::ops::Sub for Interval {
    type Output = Self;
    /// a − b
    fn sub(self, o: Self) -> Self {
        Self::new(
            add_dir(self.lo, -o.hi, true),
            add_dir(self.hi, -o.lo, false),
        )
    }
}

impl std::ops::Mul for Interval {
    type Output = Self;
    /// a · b
    fn mul(self, o: Self) -> Self {
        if self.is_zero() || o.is_zero() {
            return Self::point(0.0);
        }
        // 0 · ∞ is NaN: the whole line.
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (a, b) in [
            (self.lo, o.lo),
            (self.lo, o.hi),
            (self.hi, o.lo),
            (self.hi, o.hi),
        ] {
            let (l, h) = mul_both(a, b);
            if l.is_nan() || h.is_nan() {
                return Self::ENTIRE;
            }
            lo = lo.min(l);
            hi = hi.max(h);
        }
        Self::new(lo, hi)
    }
}

/// The hull of an operation over four endpoint pairs, each rounded in the outward direction
/// (the whole line when one is NaN).
fn hull_directed(op: fn(f64, f64, bool) -> f64, pairs: [(f64, f64); 4]) -> Interval {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (a, b) in pairs {
        let (l, h) = (op(a, b, true), op(a, b, false));
        if l.is_nan() || h.is_nan() {
            return Interval::ENTIRE;
        }
        lo = lo.min(l);
        hi = hi.max(h);
    }
    Interval::new(lo, hi)
}

impl std::ops::Div for Interval {
    type Output = Self;
    /// a / b (the whole line when b contains 0).
    fn div(self, o: Self) -> Self {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Self::ENTIRE;
        }
        hull_directed(
            div_dir,
            [
                (self.lo, o.lo),
                (self.lo, o.hi),
                (self.hi, o.lo),
                (self.hi, o.hi),
            ],
        )
    }
}

impl std::ops::Neg for Interval {
    type Output = Self;
    /// −a (exact)
    fn neg(self) -> Self {
        Self {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::expr::{Graph, Scope};

    fn iv(lo: f64, hi: f64) -> Interval {
        Interval::new(lo, hi)
    }

    #[test]
    fn operations_enclose_sampled_values() {
        let a = iv(-1.5, 2.25);
        let b = iv(0.5, 3.0);
        let samples = |i: Interval| (0..=20).map(move |k| i.lo + (i.hi - i.lo) * k as f64 / 20.0);
        for x in samples(a) {
            for y in samples(b) {
                assert!((a + b).contains(x + y));
                assert!((a - b).contains(x - y));
                assert!((a * b).contains(x * y));
                assert!((a / b).contains(x / y));
                assert!(a.max(b).contains(x.max(y)));
                assert!(b.pow(a).contains(y.powf(x)));
            }
            assert!(a.sin().contains(x.sin()));
            assert!(a.cos().contains(x.cos()));
            assert!(a.exp().contains(x.exp()));
            assert!(a.abs().contains(x.abs()));
            assert!(a.powi(2).contains(x * x));
            assert!(a.powi(3).contains(x * x * x));
            assert!(a.cosh().contains(x.cosh()));
        }
    }

    #[test]
    fn rounding_is_outward_and_exact_results_stay_exact() {
        // The float sum 0.1 + 0.2 rounds up (TwoSum's error is negative): the bounds are the
        // two floats around the exact sum.
        let s = Interval::point(0.1) + Interval::point(0.2);
        assert_eq!(s.hi, 0.1 + 0.2);
        assert_eq!(s.lo, (0.1f64 + 0.2).next_down());
        // Exact operations are not widened: 0 stays 0, 2·3 stays 6.
        let zero = Interval::point(0.0);
        assert_eq!(zero + zero, zero);
        assert_eq!(
            Interval::point(2.0) * Interval::point(3.0),
            Interval::point(6.0)
        );
        assert_eq!(
            Interval::point(1.0) / Interval::point(4.0),
            Interval::point(0.25)
        );
        assert_eq!(Interval::point(9.0).sqrt(), Interval::point(3.0));
        // 1/3 is inexact: two neighbouring floats.
        let t = Interval::point(1.0) / Interval::point(3.0);
        assert_eq!(t.lo.next_up(), t.hi);
        assert!(t.contains(1.0 / 3.0));
    }

    #[test]
    fn division_by_an_interval_holding_zero_is_everything() {
        assert_eq!(iv(1.0, 2.0) / iv(-1.0, 1.0), Interval::ENTIRE);
        assert_eq!(iv(-1.0, 2.0).ln(), Interval::ENTIRE);
    }

    #[test]
    fn sine_reaches_its_extrema_inside_the_interval() {
        let s = iv(1.0, 2.0).sin();
        assert!(s.hi >= 1.0 && s.lo <= 1.0f64.sin());
        let c = iv(3.0, 3.3).cos();
        assert!(c.lo <= -1.0 + 1e-15);
    }

    #[test]
    fn program_encloses_the_expression_over_a_box() {
        let scope = Scope {
            states: vec!["x1".into(), "x2".into()],
            params: vec![],
            uncertain: vec![],
        };
        let mut g = Graph::new();
        let e = g.parse("x2^2 - 6*x2 + sin(x1)*x2", &scope).unwrap();
        let p = IntervalProgram::new(&g, &[e]);
        let bx = [iv(-1.0, 0.5), iv(2.0, 3.0)];
        let mut regs = Registers::default();
        let mut out = [Interval::ENTIRE];
        p.eval(&bx, &mut regs, &mut out);
        for i in 0..=10 {
            for j in 0..=10 {
                let x = [-1.0 + 1.5 * i as f64 / 10.0, 2.0 + j as f64 / 10.0];
                assert!(out[0].contains(g.eval(e, &x)));
            }
        }
    }
}
