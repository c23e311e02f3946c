//! Interval arithmetic with outward rounding over the expression DAG.
//!
//! Every operation returns an interval that contains the exact result for every point of its
//! operands: the floating-point bounds are pushed outwards with `f64::next_down`/`next_up`
//! (one ulp covers round-to-nearest for + − × ÷ √), transcendental functions get a few ulps
//! more (libm is not correctly rounded), and integer powers a relative margin that grows
//! with the exponent. Undefined results (a division by an interval containing 0, the
//! logarithm of a non-positive number) become the whole line, so nothing is ever certified
//! from them. Pure Rust, so it builds for wasm32 (unlike inari).

use super::expr::{Bin, Graph, Node, NodeId, Un};

/// A closed interval [lo, hi]; the whole line is (−∞, ∞).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// How many ulps transcendental functions are widened by.
const TRANSCENDENTAL_ULPS: u32 = 4;

fn down(v: f64) -> f64 {
    if v.is_nan() {
        f64::NEG_INFINITY
    } else {
        v.next_down()
    }
}

fn up(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v.next_up()
    }
}

fn down_n(mut v: f64, n: u32) -> f64 {
    for _ in 0..n {
        v = down(v);
    }
    v
}

fn up_n(mut v: f64, n: u32) -> f64 {
    for _ in 0..n {
        v = up(v);
    }
    v
}

/// v − |v|·k·ε − tiny: a lower bound for a result computed with relative error ≤ k ε.
fn down_rel(v: f64, k: f64) -> f64 {
    down(v - v.abs() * k * f64::EPSILON - f64::MIN_POSITIVE)
}

fn up_rel(v: f64, k: f64) -> f64 {
    up(v + v.abs() * k * f64::EPSILON + f64::MIN_POSITIVE)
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
    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    /// The intersection, or None when it is empty.
    pub fn intersect(self, o: Self) -> Option<Self> {
        let lo = self.lo.max(o.lo);
        let hi = self.hi.min(o.hi);
        (lo <= hi).then_some(Self { lo, hi })
    }

    /// The smallest interval holding both.
    pub fn hull(self, o: Self) -> Self {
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
            return Self::point(1.0) / self.powi(-k);
        }
        if k == 1 {
            return self;
        }
        // powi multiplies repeatedly: relative error ≤ about 2k ε.
        let margin = 2.0 * k as f64 + 2.0;
        let pw = |v: f64| v.powi(k);
        if k % 2 == 0 {
            let a = self.abs();
            let lo = if a.lo == 0.0 {
                0.0
            } else {
                down_rel(pw(a.lo), margin).max(0.0)
            };
            Self::new(lo, up_rel(pw(a.hi), margin))
        } else {
            Self::new(down_rel(pw(self.lo), margin), up_rel(pw(self.hi), margin))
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
        Self::new(down(self.lo.sqrt()).max(0.0), up(self.hi.sqrt()))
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
        if !self.is_bounded() || self.width() >= 2.0 * PI {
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
        if !self.is_bounded() || self.width() >= PI {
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

    /// sign a ∈ {−1, 0, 1}
    pub fn sign(self) -> Self {
        let s = |v: f64| {
            if v > 0.0 {
                1.0
            } else if v < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        Self::new(s(self.lo), s(self.hi))
    }

    /// Heaviside step ∈ {0, ½, 1}
    pub fn step(self) -> Self {
        let s = |v: f64| {
            if v > 0.0 {
                1.0
            } else if v < 0.0 {
                0.0
            } else {
                0.5
            }
        };
        Self::new(s(self.lo), s(self.hi))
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
        (o * self.ln()).exp()
    }

    /// atan2(a, b): only the trivially true enclosure [−π, π] unless b > 0.
    pub fn atan2(self, o: Self) -> Self {
        if o.lo > 0.0 {
            // atan2(y, x) = atan(y / x) for x > 0.
            return (self / o).unary(Un::Atan);
        }
        let pi = up(std::f64::consts::PI);
        Self::new(-pi, pi)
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

impl std::ops::Add for Interval {
    type Output = Self;
    /// a + b
    fn add(self, o: Self) -> Self {
        Self::new(down(self.lo + o.lo), up(self.hi + o.hi))
    }
}

impl std::ops::Sub for Interval {
    type Output = Self;
    /// a − b
    fn sub(self, o: Self) -> Self {
        Self::new(down(self.lo - o.hi), up(self.hi - o.lo))
    }
}

impl std::ops::Mul for Interval {
    type Output = Self;
    /// a · b
    fn mul(self, o: Self) -> Self {
        if self.is_zero() || o.is_zero() {
            return Self::point(0.0);
        }
        // 0 · ∞ is NaN: hull_outward then gives the whole line.
        hull_outward([
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ])
    }
}

/// The hull of four rounded endpoint results, pushed out by an ulp (the whole line when
/// one is NaN).
fn hull_outward(p: [f64; 4]) -> Interval {
    if p.iter().any(|v| v.is_nan()) {
        return Interval::ENTIRE;
    }
    let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Interval::new(down(lo), up(hi))
}

impl std::ops::Div for Interval {
    type Output = Self;
    /// a / b (the whole line when b contains 0).
    fn div(self, o: Self) -> Self {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Self::ENTIRE;
        }
        hull_outward([
            self.lo / o.lo,
            self.lo / o.hi,
            self.hi / o.lo,
            self.hi / o.hi,
        ])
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

/// A set of output nodes evaluated over boxes: the reachable nodes in topological order.
#[derive(Debug, Clone)]
pub struct IntervalProgram {
    order: Vec<NodeId>,
    nodes: Vec<Node>,
    slot: Vec<u32>,
    outputs: Vec<u32>,
}

impl IntervalProgram {
    /// Collects what the outputs need. Node ids are topological (children are interned
    /// before their parents), so sorting the reachable ids orders the evaluation.
    pub fn new(graph: &Graph, outputs: &[NodeId]) -> Self {
        let mut reachable = vec![false; graph.len()];
        let mut stack: Vec<NodeId> = outputs.to_vec();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut reachable[id as usize], true) {
                continue;
            }
            match graph.node(id) {
                Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
                Node::Bin(_, a, b) => {
                    stack.push(a);
                    stack.push(b);
                }
                Node::Const(_) | Node::Var(_) => {}
            }
        }
        let order: Vec<NodeId> = (0..graph.len() as NodeId)
            .filter(|&i| reachable[i as usize])
            .collect();
        let mut slot = vec![u32::MAX; graph.len()];
        for (k, &id) in order.iter().enumerate() {
            slot[id as usize] = k as u32;
        }
        let remap = |id: NodeId| slot[id as usize];
        let nodes = order
            .iter()
            .map(|&id| match graph.node(id) {
                Node::Un(op, a) => Node::Un(op, remap(a)),
                Node::PowI(a, k) => Node::PowI(remap(a), k),
                Node::Bin(op, a, b) => Node::Bin(op, remap(a), remap(b)),
                n => n,
            })
            .collect();
        let outputs = outputs.iter().map(|&o| remap(o)).collect();
        Self {
            order,
            nodes,
            slot,
            outputs,
        }
    }

    /// Number of outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Number of nodes evaluated per call.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether there is nothing to evaluate.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Evaluates every output over the box `x` (one interval per variable); `regs` is
    /// working memory reused between calls.
    pub fn eval(&self, x: &[Interval], regs: &mut Vec<Interval>, out: &mut [Interval]) {
        regs.clear();
        for &node in &self.nodes {
            let v = match node {
                Node::Const(c) => Interval::point(c),
                Node::Var(i) => x.get(i as usize).copied().unwrap_or(Interval::ENTIRE),
                Node::Un(op, a) => regs[a as usize].unary(op),
                Node::PowI(a, k) => regs[a as usize].powi(k),
                Node::Bin(op, a, b) => regs[a as usize].binary(op, regs[b as usize]),
            };
            regs.push(v);
        }
        for (o, &s) in out.iter_mut().zip(&self.outputs) {
            *o = regs[s as usize];
        }
    }

    /// Whether a graph node is among the ones this program evaluates.
    pub fn uses(&self, id: NodeId) -> bool {
        self.slot.get(id as usize).is_some_and(|&s| s != u32::MAX)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::expr::Scope;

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
    fn rounding_is_outward() {
        // 0.1 + 0.2 is not representable: the true sum lies strictly inside.
        let s = Interval::point(0.1) + Interval::point(0.2);
        assert!(s.lo < 0.1 + 0.2 && s.hi > 0.1 + 0.2);
        assert!(s.width() < 1e-15);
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
        };
        let mut g = Graph::new();
        let e = g.parse("x2^2 - 6*x2 + sin(x1)*x2", &scope).unwrap();
        let p = IntervalProgram::new(&g, &[e]);
        let bx = [iv(-1.0, 0.5), iv(2.0, 3.0)];
        let mut regs = Vec::new();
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
