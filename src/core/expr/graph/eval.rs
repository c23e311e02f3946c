//! Evaluation at a point: a node by memoised recursion, and the floating-point semantics
//! of every function (sign(0) = 0, step(0) = ½, NaN-propagating min/max with −0 < +0).

use std::collections::HashMap;

use super::{Bin, Graph, Node, NodeId, Un};

impl Graph {
    /// Evaluates a node at one point (reference path; the hot path is [`crate::core::expr::Program`]).
    pub fn eval(&self, id: NodeId, x: &[f64]) -> f64 {
        let mut memo: HashMap<NodeId, f64> = HashMap::new();
        self.eval_memo(id, x, &mut memo)
    }

    fn eval_memo(&self, id: NodeId, x: &[f64], memo: &mut HashMap<NodeId, f64>) -> f64 {
        if let Some(&v) = memo.get(&id) {
            return v;
        }
        let v = match self.node(id) {
            Node::Const(c) => c,
            Node::Var(i) => x.get(i as usize).copied().unwrap_or(f64::NAN),
            Node::Un(op, a) => eval_un(op, self.eval_memo(a, x, memo)),
            Node::PowI(a, k) => self.eval_memo(a, x, memo).powi(k),
            Node::Bin(op, a, b) => {
                let a = self.eval_memo(a, x, memo);
                let b = self.eval_memo(b, x, memo);
                eval_bin(op, a, b)
            }
        };
        memo.insert(id, v);
        v
    }
}
/// Evaluates a unary function.
#[inline]
pub fn eval_un(op: Un, v: f64) -> f64 {
    match op {
        Un::Neg => -v,
        Un::Sin => v.sin(),
        Un::Cos => v.cos(),
        Un::Tan => v.tan(),
        Un::Exp => v.exp(),
        Un::Ln => v.ln(),
        Un::Sqrt => v.sqrt(),
        Un::Abs => v.abs(),
        Un::Sign => sign(v),
        Un::Tanh => v.tanh(),
        Un::Sinh => v.sinh(),
        Un::Cosh => v.cosh(),
        Un::Atan => v.atan(),
        Un::Sat => {
            if v.is_nan() {
                v
            } else {
                v.clamp(-1.0, 1.0)
            }
        }
        Un::Step => step(v),
    }
}

/// sign with sign(0) = 0 and NaN preserved.
#[inline]
pub fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        v * 0.0
    }
}

/// A non-finite constant in words: "infinite" (±∞) or "undefined" (NaN).
pub fn describe_non_finite(v: f64) -> &'static str {
    if v.is_nan() {
        "undefined"
    } else if v > 0.0 {
        "+infinite"
    } else {
        "−infinite"
    }
}

/// Heaviside step with step(0) = ½ and NaN preserved.
#[inline]
pub fn step(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        0.0
    } else if v == 0.0 {
        0.5
    } else {
        v
    }
}

/// Evaluates a binary function.
#[inline]
pub fn eval_bin(op: Bin, a: f64, b: f64) -> f64 {
    match op {
        Bin::Add => a + b,
        Bin::Sub => a - b,
        Bin::Mul => a * b,
        Bin::Div => a / b,
        Bin::Pow => a.powf(b),
        Bin::Atan2 => a.atan2(b),
        Bin::Min => nan_min(a, b),
        Bin::Max => nan_max(a, b),
    }
}

/// The larger of a and b: NaN if either is NaN, and +0 for max(−0, +0) in either order
/// (IEEE 754-2019 `maximum`). Written out with comparisons because `f64::max` leaves the
/// zeros' order unspecified (a debug and a release build pick different ones), and min/max
/// nodes are shared by either operand order.
#[inline]
pub fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a > b {
        a
    } else if b > a || a.is_sign_negative() {
        // b is larger, or equal to a and a is −0 (so b is −0 or +0).
        b
    } else {
        a
    }
}

/// The smaller of a and b: NaN if either is NaN, and −0 for min(−0, +0) in either order
/// (IEEE 754-2019 `minimum`; see [`nan_max`]).
#[inline]
pub fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else if a < b {
        a
    } else if b < a {
        b
    } else if a.is_sign_negative() {
        a
    } else {
        b
    }
}
