//! Simplification as a node is built: constant folding (with the enclosure of every rounded
//! constant) and the 0/1 identities of +, −, ×, ÷ and powers.

use super::{Bin, Graph, Node, NodeId, Un};
use crate::core::expr::interval::Interval;

impl Graph {
    /// a + b: 0 identities, negations become subtractions, constants go to the right and
    /// fold into a constant term there; otherwise the operands in id order.
    pub(super) fn fold_add(
        &mut self,
        a: NodeId,
        b: NodeId,
        ca: Option<f64>,
        cb: Option<f64>,
    ) -> NodeId {
        if ca == Some(0.0) {
            return b;
        }
        if cb == Some(0.0) {
            return a;
        }
        if let Node::Un(Un::Neg, nb) = self.node(b) {
            return self.sub(a, nb);
        }
        if let Node::Un(Un::Neg, na) = self.node(a) {
            return self.sub(b, na);
        }
        // a + (-c)*y -> a - c*y
        if let Node::Bin(Bin::Mul, c, y) = self.node(b)
            && let Some(cv) = self.as_const(c)
            && cv < 0.0
        {
            let pc = self.folded(-cv, -self.enc(c));
            let m = self.mul(pc, y);
            return self.sub(a, m);
        }
        // Constants to the right for readability: c + x -> x + c.
        if ca.is_some() {
            return self.add(b, a);
        }
        if let Some(c2) = cb {
            return self.add_constant(a, b, c2);
        }
        let (x, y) = if ca.is_none() && cb.is_none() && a > b {
            (b, a)
        } else {
            (a, b)
        };
        self.intern(Node::Bin(Bin::Add, x, y))
    }

    /// x + c for a constant c (b = c): folds (x ± c1) + c and keeps the constant's sign
    /// readable, x − |c|.
    fn add_constant(&mut self, a: NodeId, b: NodeId, c2: f64) -> NodeId {
        match self.node(a) {
            Node::Bin(Bin::Add, x, c1) if self.as_const(c1).is_some() => {
                let exact = self.enc(c1) + self.enc(b);
                let c = self.folded(self.as_const(c1).unwrap_or(0.0) + c2, exact);
                return self.add(x, c);
            }
            Node::Bin(Bin::Sub, x, c1) if self.as_const(c1).is_some() => {
                let exact = self.enc(b) - self.enc(c1);
                let c = self.folded(c2 - self.as_const(c1).unwrap_or(0.0), exact);
                return self.add(x, c);
            }
            _ => {}
        }
        if c2 < 0.0 {
            let c = self.folded(-c2, -self.enc(b));
            return self.intern(Node::Bin(Bin::Sub, a, c));
        }
        self.intern(Node::Bin(Bin::Add, a, b))
    }

    /// a − b: 0 identities, x − x = 0 where that folds, x − c = x + (−c), a − (−b) = a + b.
    pub(super) fn fold_sub(
        &mut self,
        a: NodeId,
        b: NodeId,
        ca: Option<f64>,
        cb: Option<f64>,
    ) -> NodeId {
        if cb == Some(0.0) {
            return a;
        }
        if ca == Some(0.0) {
            return self.neg(b);
        }
        if a == b && self.zero_folds(a) {
            return self.constant(0.0);
        }
        if let Some(c) = cb {
            let m = self.folded(-c, -self.enc(b));
            return self.add(a, m);
        }
        if let Node::Un(Un::Neg, nb) = self.node(b) {
            return self.add(a, nb);
        }
        self.intern(Node::Bin(Bin::Sub, a, b))
    }

    /// a · b: 0, ±1 and a·a identities, negations pulled out, constants first (c1·(c2·x)
    /// folds); otherwise the operands in id order.
    pub(super) fn fold_mul(
        &mut self,
        a: NodeId,
        b: NodeId,
        ca: Option<f64>,
        cb: Option<f64>,
    ) -> NodeId {
        if (ca == Some(0.0) && self.zero_folds(b)) || (cb == Some(0.0) && self.zero_folds(a)) {
            return self.constant(0.0);
        }
        if ca == Some(1.0) {
            return b;
        }
        if cb == Some(1.0) {
            return a;
        }
        if ca == Some(-1.0) {
            return self.neg(b);
        }
        if cb == Some(-1.0) {
            return self.neg(a);
        }
        if a == b {
            return self.powi(a, 2);
        }
        // Pull negations out: (-a)*b = -(a*b).
        if let Node::Un(Un::Neg, na) = self.node(a) {
            let m = self.mul(na, b);
            return self.neg(m);
        }
        if let Node::Un(Un::Neg, nb) = self.node(b) {
            let m = self.mul(a, nb);
            return self.neg(m);
        }
        // Constants first: x*c -> c*x; fold c1*(c2*x).
        if cb.is_some() {
            return self.mul(b, a);
        }
        if let Some(c1) = ca
            && let Node::Bin(Bin::Mul, l, r) = self.node(b)
            && let Some(c2) = self.as_const(l)
        {
            let exact = self.enc(a) * self.enc(l);
            let c = self.folded(c1 * c2, exact);
            return self.mul(c, r);
        }
        let (x, y) = if ca.is_none() && a > b {
            (b, a)
        } else {
            (a, b)
        };
        self.intern(Node::Bin(Bin::Mul, x, y))
    }

    /// a / b: x/1 = x, 0/x = 0 inside derivatives, x/c = (1/c)·x where 1/c is exact.
    pub(super) fn fold_div(
        &mut self,
        a: NodeId,
        b: NodeId,
        ca: Option<f64>,
        cb: Option<f64>,
    ) -> NodeId {
        if cb == Some(1.0) {
            return a;
        }
        if ca == Some(0.0) && self.in_diff > 0 {
            return self.constant(0.0);
        }
        // x / c = (1/c)·x only when 1/c is exact (c a power of two) and c is too.
        if let Some(c) = cb
            && c != 0.0
            && self.enc(b) == Interval::point(c)
            && (1.0 / c).is_finite()
            && (1.0 / c).mul_add(c, -1.0) == 0.0
        {
            let inv = self.constant(1.0 / c);
            return self.mul(inv, a);
        }
        self.intern(Node::Bin(Bin::Div, a, b))
    }

    /// a ^ b: small integer exponents become powi, ^0.5 becomes sqrt.
    pub(super) fn fold_pow(&mut self, a: NodeId, b: NodeId, cb: Option<f64>) -> NodeId {
        if let Some(k) = cb
            && k.fract() == 0.0
            && k.abs() <= 64.0
        {
            return self.powi(a, k as i32);
        }
        if cb == Some(0.5) {
            return self.un(Un::Sqrt, a);
        }
        self.intern(Node::Bin(Bin::Pow, a, b))
    }
}
