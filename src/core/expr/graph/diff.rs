//! Symbolic differentiation ∂e/∂x_i on the graph, memoised, with the almost-everywhere
//! derivatives of the nonsmooth functions (abs, sign, min, max, sat through `step`).

use super::{Bin, Graph, Node, NodeId, Un};

impl Graph {
    /// ∂e/∂x_var, simplified. Nonsmooth functions get their almost-everywhere derivative:
    /// abs' = sign, sign' = 0, min/max pick the active argument (½ each at ties),
    /// sat' = 1 inside (−1, 1) and 0 outside.
    pub fn diff(&mut self, e: NodeId, var: u32) -> NodeId {
        if let Some(&d) = self.diff_memo.get(&(e, var)) {
            return d;
        }
        self.in_diff += 1;
        let d = self.diff_uncached(e, var);
        self.in_diff -= 1;
        self.diff_memo.insert((e, var), d);
        d
    }

    fn diff_uncached(&mut self, e: NodeId, var: u32) -> NodeId {
        match self.node(e) {
            Node::Const(_) => self.constant(0.0),
            Node::Var(i) => self.constant(if i == var { 1.0 } else { 0.0 }),
            Node::Un(op, a) => {
                let da = self.diff(a, var);
                if self.as_const(da) == Some(0.0) {
                    self.constant(0.0)
                } else {
                    let outer = self.un_derivative(op, a, e);
                    self.mul(outer, da)
                }
            }
            Node::PowI(a, k) => {
                let da = self.diff(a, var);
                let p = self.powi(a, k - 1);
                let kc = self.constant(k as f64);
                let kp = self.mul(kc, p);
                self.mul(kp, da)
            }
            Node::Bin(op, a, b) => {
                let da = self.diff(a, var);
                let db = self.diff(b, var);
                self.bin_derivative(op, (a, da), (b, db), e)
            }
        }
    }

    /// f′(a) for e = f(a) a unary node (the chain rule's outer factor).
    fn un_derivative(&mut self, op: Un, a: NodeId, e: NodeId) -> NodeId {
        match op {
            Un::Neg => self.constant(-1.0),
            Un::Sin => self.un(Un::Cos, a),
            Un::Cos => {
                let s = self.un(Un::Sin, a);
                self.neg(s)
            }
            Un::Tan => {
                let t = self.un(Un::Tan, a);
                let t2 = self.powi(t, 2);
                let one = self.constant(1.0);
                self.add(t2, one)
            }
            Un::Exp => e,
            Un::Ln => {
                let one = self.constant(1.0);
                self.div(one, a)
            }
            Un::Sqrt => {
                let half = self.constant(0.5);
                self.div(half, e)
            }
            Un::Abs => self.un(Un::Sign, a),
            Un::Sign | Un::Step => self.constant(0.0),
            Un::Tanh => {
                let t2 = self.powi(e, 2);
                let one = self.constant(1.0);
                self.sub(one, t2)
            }
            Un::Sinh => self.un(Un::Cosh, a),
            Un::Cosh => self.un(Un::Sinh, a),
            Un::Atan => {
                let a2 = self.powi(a, 2);
                let one = self.constant(1.0);
                let den = self.add(a2, one);
                self.div(one, den)
            }
            Un::Sat => {
                let ab = self.un(Un::Abs, a);
                let one = self.constant(1.0);
                let m = self.sub(one, ab);
                self.un(Un::Step, m)
            }
        }
    }

    /// d(a op b) for e = a op b, from the operands and their derivatives da, db.
    fn bin_derivative(
        &mut self,
        op: Bin,
        (a, da): (NodeId, NodeId),
        (b, db): (NodeId, NodeId),
        e: NodeId,
    ) -> NodeId {
        match op {
            Bin::Add => self.add(da, db),
            Bin::Sub => self.sub(da, db),
            Bin::Mul => {
                let l = self.mul(da, b);
                let r = self.mul(a, db);
                self.add(l, r)
            }
            Bin::Div => {
                // (da*b - a*db)/b^2 = da/b - a*db/b^2
                let t1 = self.div(da, b);
                let adb = self.mul(a, db);
                let b2 = self.powi(b, 2);
                let t2 = self.div(adb, b2);
                self.sub(t1, t2)
            }
            Bin::Pow => {
                // d(a^b) = a^b * (db*ln a + b*da/a)
                let lna = self.un(Un::Ln, a);
                let t1 = self.mul(db, lna);
                let bda = self.mul(b, da);
                let t2 = self.div(bda, a);
                let s = self.add(t1, t2);
                self.mul(e, s)
            }
            Bin::Atan2 => {
                // atan2(y, x)' = (x dy - y dx)/(x^2 + y^2)
                let xdy = self.mul(b, da);
                let ydx = self.mul(a, db);
                let num = self.sub(xdy, ydx);
                let x2 = self.powi(b, 2);
                let y2 = self.powi(a, 2);
                let den = self.add(x2, y2);
                self.div(num, den)
            }
            Bin::Min | Bin::Max => {
                // max: da*step(a-b) + db*step(b-a); min swaps.
                let (hi, lo) = if op == Bin::Max { (a, b) } else { (b, a) };
                let d1 = self.sub(hi, lo);
                let s1 = self.un(Un::Step, d1);
                let d2 = self.sub(lo, hi);
                let s2 = self.un(Un::Step, d2);
                let (w_a, w_b) = if op == Bin::Max { (s1, s2) } else { (s2, s1) };
                let l = self.mul(da, w_a);
                let r = self.mul(db, w_b);
                self.add(l, r)
            }
        }
    }
}
