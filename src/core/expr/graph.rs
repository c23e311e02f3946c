//! A hash-consed expression DAG: simplifying constructors, symbolic differentiation and
//! readable printing. Structurally equal subexpressions share one node (CSE for free).

use std::collections::HashMap;

use super::parse::{Ast, BinaryOp, ParseError};
use crate::core::expr::interval::Interval;

/// Index of a node in a [`Graph`].
pub type NodeId = u32;

/// Unary functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Un {
    /// `-a`
    Neg,
    /// `sin a`
    Sin,
    /// `cos a`
    Cos,
    /// `tan a`
    Tan,
    /// `exp a`
    Exp,
    /// natural logarithm
    Ln,
    /// `sqrt a`
    Sqrt,
    /// `|a|`
    Abs,
    /// sign: −1, 0, 1
    Sign,
    /// `tanh a`
    Tanh,
    /// `sinh a`
    Sinh,
    /// `cosh a`
    Cosh,
    /// `atan a`
    Atan,
    /// clamp to [−1, 1]
    Sat,
    /// Heaviside step: 1 for a > 0, ½ at 0, 0 for a < 0 (derivative of abs/min/max/sat).
    Step,
}

/// Binary functions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Bin {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
    /// `a ^ b` with a real exponent
    Pow,
    /// `atan2(a, b)`
    Atan2,
    /// `min(a, b)`
    Min,
    /// `max(a, b)`
    Max,
}

impl Un {
    /// The functions a scenario can call, by name ("log" is also ln; step is internal).
    const CALLABLE: [Un; 13] = [
        Un::Sin,
        Un::Cos,
        Un::Tan,
        Un::Exp,
        Un::Ln,
        Un::Sqrt,
        Un::Abs,
        Un::Sign,
        Un::Tanh,
        Un::Sinh,
        Un::Cosh,
        Un::Atan,
        Un::Sat,
    ];

    /// The function's name in the expression language ("-" for the negation).
    pub fn name(self) -> &'static str {
        match self {
            Un::Neg => "-",
            Un::Sin => "sin",
            Un::Cos => "cos",
            Un::Tan => "tan",
            Un::Exp => "exp",
            Un::Ln => "ln",
            Un::Sqrt => "sqrt",
            Un::Abs => "abs",
            Un::Sign => "sign",
            Un::Tanh => "tanh",
            Un::Sinh => "sinh",
            Un::Cosh => "cosh",
            Un::Atan => "atan",
            Un::Sat => "sat",
            Un::Step => "step",
        }
    }

    /// The unary function a scenario calls by `name`, if it is one.
    pub fn callable(name: &str) -> Option<Un> {
        if name == "log" {
            return Some(Un::Ln);
        }
        Self::CALLABLE.into_iter().find(|u| u.name() == name)
    }
}

impl Bin {
    /// The name of a binary function written as a call (atan2, min, max).
    fn call_name(self) -> Option<&'static str> {
        match self {
            Bin::Atan2 => Some("atan2"),
            Bin::Min => Some("min"),
            Bin::Max => Some("max"),
            _ => None,
        }
    }
}

/// One node of the DAG.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Node {
    /// A constant.
    Const(f64),
    /// Input variable number `i` (a state).
    Var(u32),
    /// A unary function.
    Un(Un, NodeId),
    /// A binary function.
    Bin(Bin, NodeId, NodeId),
    /// `a ^ k` with an integer exponent.
    PowI(NodeId, i32),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Var(u32),
    Un(Un, NodeId),
    Bin(Bin, NodeId, NodeId),
    PowI(NodeId, i32),
}

impl From<Node> for Key {
    fn from(n: Node) -> Self {
        match n {
            // Normalise -0.0 to 0.0 so both share a node.
            Node::Const(v) => Key::Const(if v == 0.0 { 0u64 } else { v.to_bits() }),
            Node::Var(i) => Key::Var(i),
            Node::Un(u, a) => Key::Un(u, a),
            Node::Bin(b, x, y) => Key::Bin(b, x, y),
            Node::PowI(a, k) => Key::PowI(a, k),
        }
    }
}

/// Names an expression may refer to, and what they resolve to.
#[derive(Debug, Clone, Default)]
pub struct Scope {
    /// State names, in order (become `Var(i)`).
    pub states: Vec<String>,
    /// Parameter names and values (folded in as constants).
    pub params: Vec<(String, f64)>,
}

/// The expression DAG.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Key, NodeId>,
    diff_memo: HashMap<(NodeId, u32), NodeId>,
    /// Enclosures of the exact values of constants that folding rounded (1e17 + 9, 1/10, π):
    /// interval evaluation uses these, so a certificate is about the expression typed.
    inexact: HashMap<NodeId, Interval>,
    /// Whether a node is defined everywhere (no division, ln, sqrt, tan, real power, atan2
    /// or negative integer power inside): only then may 0·e, e − e fold away.
    total: Vec<bool>,
    /// Positive while differentiating: a derivative's terms are defined wherever the
    /// function is (which the certificate checks on F itself), so zero terms always fold.
    in_diff: u32,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// The node behind an id.
    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id as usize]
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph is empty.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    fn intern(&mut self, n: Node) -> NodeId {
        let key = Key::from(n);
        if let Some(&id) = self.index.get(&key) {
            return id;
        }
        let id = self.nodes.len() as NodeId;
        let total = match n {
            Node::Const(c) => c.is_finite(),
            Node::Var(_) => true,
            Node::Un(op, a) => self.total[a as usize] && !matches!(op, Un::Ln | Un::Sqrt | Un::Tan),
            Node::PowI(a, k) => self.total[a as usize] && k >= 0,
            Node::Bin(op, a, b) => {
                self.total[a as usize]
                    && self.total[b as usize]
                    && !matches!(op, Bin::Div | Bin::Pow | Bin::Atan2)
            }
        };
        self.nodes.push(n);
        self.total.push(total);
        self.index.insert(key, id);
        id
    }

    /// An enclosure of the exact value of a constant node (a point unless folding rounded).
    pub fn const_enclosure(&self, id: NodeId) -> Option<Interval> {
        match self.node(id) {
            Node::Const(c) => Some(
                self.inexact
                    .get(&id)
                    .copied()
                    .unwrap_or_else(|| Interval::point(c)),
            ),
            _ => None,
        }
    }

    /// A constant known only to lie in `exact` (the float `v` inside it is what point
    /// evaluation uses): e.g. an entry of W⁻¹ enclosed rigorously.
    pub fn enclosed_constant(&mut self, v: f64, exact: Interval) -> NodeId {
        self.folded(v, exact)
    }

    /// A folded constant: the float `v` and an enclosure of the exact value it stands for.
    /// A rounded one gets a node of its own, never shared with an exact constant of the same
    /// float value (1e17 + 7 is not 1e17, so `1e17·x − (1e17 + 7)·x` must not fold to 0).
    fn folded(&mut self, v: f64, exact: Interval) -> NodeId {
        let v = if v == 0.0 { 0.0 } else { v };
        if exact == Interval::point(v) || !v.is_finite() {
            return self.constant(v);
        }
        let id = self.nodes.len() as NodeId;
        self.nodes.push(Node::Const(v));
        self.total.push(true);
        self.inexact.insert(id, exact.hull(Interval::point(v)));
        id
    }

    fn enc(&self, id: NodeId) -> Interval {
        self.const_enclosure(id).unwrap_or(Interval::ENTIRE)
    }

    /// Whether `0·e` or `e − e` may fold to 0 (e defined everywhere, or inside a derivative).
    fn zero_folds(&self, e: NodeId) -> bool {
        self.in_diff > 0 || self.total[e as usize]
    }

    /// The constant value of a node, if it is one.
    pub fn as_const(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Const(v) => Some(v),
            _ => None,
        }
    }

    /// A constant node.
    pub fn constant(&mut self, v: f64) -> NodeId {
        self.intern(Node::Const(if v == 0.0 { 0.0 } else { v }))
    }

    /// A variable node.
    pub fn var(&mut self, i: u32) -> NodeId {
        self.intern(Node::Var(i))
    }

    /// `f(a)` with constant folding and a few identities.
    pub fn un(&mut self, op: Un, a: NodeId) -> NodeId {
        if let Some(v) = self.as_const(a) {
            let exact = self.enc(a).unary(op);
            return self.folded(eval_un(op, v), exact);
        }
        match (op, self.node(a)) {
            (Un::Neg, Node::Un(Un::Neg, inner)) => return inner,
            (Un::Abs, Node::Un(Un::Abs | Un::Exp | Un::Cosh, _)) => return a,
            (Un::Abs, Node::Un(Un::Neg, inner)) => return self.un(Un::Abs, inner),
            _ => {}
        }
        self.intern(Node::Un(op, a))
    }

    /// `a + b`
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.bin(Bin::Add, a, b)
    }
    /// `a - b`
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.bin(Bin::Sub, a, b)
    }
    /// `a * b`
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.bin(Bin::Mul, a, b)
    }
    /// `a / b`
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.bin(Bin::Div, a, b)
    }
    /// `-a`
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.un(Un::Neg, a)
    }

    /// `a ^ k`, integer exponent.
    pub fn powi(&mut self, a: NodeId, k: i32) -> NodeId {
        if let Some(v) = self.as_const(a) {
            let exact = self.enc(a).powi(k);
            return self.folded(v.powi(k), exact);
        }
        match k {
            0 => self.constant(1.0),
            1 => a,
            _ => {
                // (x^j)^k = x^(jk), except that (x⁻¹)⁻¹ is undefined at 0 and x is not.
                if let Node::PowI(inner, j) = self.node(a)
                    && !(j < 0 && k < 0)
                    && let Some(jk) = j.checked_mul(k)
                    && jk != i32::MIN
                {
                    return self.powi(inner, jk);
                }
                self.intern(Node::PowI(a, k))
            }
        }
    }

    /// A binary node with simplification: constants fold (with the enclosure of their exact
    /// value), then each operator's identities apply.
    pub fn bin(&mut self, op: Bin, a: NodeId, b: NodeId) -> NodeId {
        let (ca, cb) = (self.as_const(a), self.as_const(b));
        if let (Some(x), Some(y)) = (ca, cb) {
            let exact = self.enc(a).binary(op, self.enc(b));
            return self.folded(eval_bin(op, x, y), exact);
        }
        match op {
            Bin::Add => self.fold_add(a, b, ca, cb),
            Bin::Sub => self.fold_sub(a, b, ca, cb),
            Bin::Mul => self.fold_mul(a, b, ca, cb),
            Bin::Div => self.fold_div(a, b, ca, cb),
            Bin::Pow => self.fold_pow(a, b, cb),
            Bin::Min | Bin::Max => {
                if a == b {
                    return a;
                }
                let (x, y) = if a > b { (b, a) } else { (a, b) };
                self.intern(Node::Bin(op, x, y))
            }
            Bin::Atan2 => self.intern(Node::Bin(op, a, b)),
        }
    }

    /// a + b: 0 identities, negations become subtractions, constants go to the right and
    /// fold into a constant term there; otherwise the operands in id order.
    fn fold_add(&mut self, a: NodeId, b: NodeId, ca: Option<f64>, cb: Option<f64>) -> NodeId {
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
    fn fold_sub(&mut self, a: NodeId, b: NodeId, ca: Option<f64>, cb: Option<f64>) -> NodeId {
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
    fn fold_mul(&mut self, a: NodeId, b: NodeId, ca: Option<f64>, cb: Option<f64>) -> NodeId {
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
    fn fold_div(&mut self, a: NodeId, b: NodeId, ca: Option<f64>, cb: Option<f64>) -> NodeId {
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
    fn fold_pow(&mut self, a: NodeId, b: NodeId, cb: Option<f64>) -> NodeId {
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

    /// Lowers a parsed AST, resolving names against `scope`.
    pub fn lower(&mut self, ast: &Ast, scope: &Scope) -> Result<NodeId, ParseError> {
        Ok(match ast {
            Ast::Num(v) => self.constant(*v),
            Ast::Name(name, span) => {
                if let Some(i) = scope.states.iter().position(|s| s == name) {
                    self.var(i as u32)
                } else if let Some((_, v)) = scope.params.iter().find(|(p, _)| p == name) {
                    let id = self.constant(*v);
                    self.finite_or_err(id, span)?
                } else if name == "pi" {
                    let v = std::f64::consts::PI;
                    self.folded(v, Interval::new(v.next_down(), v.next_up()))
                } else if name == "e" {
                    let v = std::f64::consts::E;
                    self.folded(v, Interval::new(v.next_down(), v.next_up()))
                } else {
                    let mut msg = format!(
                        "unknown name `{name}`; the states are {}",
                        scope.states.join(", ")
                    );
                    if !scope.params.is_empty() {
                        let ps: Vec<&str> = scope.params.iter().map(|(p, _)| p.as_str()).collect();
                        msg.push_str(&format!(" and the parameters are {}", ps.join(", ")));
                    }
                    return Err(ParseError {
                        span: span.clone(),
                        message: msg,
                    });
                }
            }
            Ast::Neg(a, _) => {
                let a = self.lower(a, scope)?;
                self.neg(a)
            }
            Ast::Binary(op, a, b, span) => {
                let a = self.lower(a, scope)?;
                let b = self.lower(b, scope)?;
                let op = match op {
                    BinaryOp::Add => Bin::Add,
                    BinaryOp::Sub => Bin::Sub,
                    BinaryOp::Mul => Bin::Mul,
                    BinaryOp::Div => Bin::Div,
                    BinaryOp::Pow => Bin::Pow,
                };
                let id = self.bin(op, a, b);
                self.finite_or_err(id, span)?
            }
            Ast::Call(name, args, span) => {
                let mut ids = Vec::with_capacity(args.len());
                for a in args {
                    ids.push(self.lower(a, scope)?);
                }
                let un = Un::callable(name);
                let id = if let Some(u) = un {
                    self.un(u, ids[0])
                } else {
                    let b = match name.as_str() {
                        "atan2" => Bin::Atan2,
                        "min" => Bin::Min,
                        _ => Bin::Max,
                    };
                    self.bin(b, ids[0], ids[1])
                };
                self.finite_or_err(id, span)?
            }
        })
    }

    /// `id`, unless it folded to a non-finite constant (1/0, ln(0), 1e308^2): then an error
    /// located at `span`, the text that folded to it.
    fn finite_or_err(
        &self,
        id: NodeId,
        span: &std::ops::Range<usize>,
    ) -> Result<NodeId, ParseError> {
        match self.as_const(id) {
            Some(v) if !v.is_finite() => Err(ParseError {
                span: span.clone(),
                message: format!(
                    "this part is {} for every x (a constant that is not a finite number)",
                    describe_non_finite(v)
                ),
            }),
            _ => Ok(id),
        }
    }

    /// The first constant node reachable from `roots` that is not a finite number.
    pub fn non_finite_constant(&self, roots: &[NodeId]) -> Option<f64> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<NodeId> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id as usize], true) {
                continue;
            }
            match self.node(id) {
                Node::Const(v) if !v.is_finite() => return Some(v),
                Node::Const(_) | Node::Var(_) => {}
                Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
                Node::Bin(_, a, b) => {
                    stack.push(a);
                    stack.push(b);
                }
            }
        }
        None
    }

    /// Parses and lowers `src` in one go.
    pub fn parse(&mut self, src: &str, scope: &Scope) -> Result<NodeId, ParseError> {
        let ast = super::parse::parse(src)?;
        self.lower(&ast, scope)
    }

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

    /// Evaluates a node at one point (reference path; the hot path is [`super::Program`]).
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

    /// Prints an expression readably, with the given variable names.
    pub fn display(&self, id: NodeId, names: &[String]) -> String {
        let mut s = String::new();
        self.fmt_prec(id, names, 0, &mut s);
        s
    }

    // Precedence: 0 sum, 1 product, 2 unary minus, 3 power, 4 atom.
    fn fmt_prec(&self, id: NodeId, names: &[String], ctx: u8, out: &mut String) {
        let (prec, text) = match self.node(id) {
            Node::Const(v) => {
                // A folded constant that rounded (0.1·3) prints as the shortest decimal
                // inside the enclosure of its exact value (0.3), not its float's digits.
                let t = match self.inexact.get(&id) {
                    Some(e) => fmt_num(shortest_within(v, e.lo, e.hi)),
                    None => fmt_num(v),
                };
                (if v < 0.0 { 2 } else { 4 }, t)
            }
            Node::Var(i) => (
                4,
                names
                    .get(i as usize)
                    .cloned()
                    .unwrap_or_else(|| format!("x{}", i + 1)),
            ),
            Node::Un(Un::Neg, a) => {
                let mut t = String::from("-");
                self.fmt_prec(a, names, 2, &mut t);
                (2, t)
            }
            Node::Un(op, a) => {
                let mut t = format!("{}(", op.name());
                self.fmt_prec(a, names, 0, &mut t);
                t.push(')');
                (4, t)
            }
            Node::PowI(a, k) => {
                let mut t = String::new();
                self.fmt_prec(a, names, 4, &mut t);
                t.push('^');
                if k < 0 {
                    t.push_str(&format!("({k})"));
                } else {
                    t.push_str(&k.to_string());
                }
                (3, t)
            }
            Node::Bin(op, a, b) => self.fmt_bin(op, a, b, names),
        };
        if prec < ctx || (prec == 2 && ctx == 2 && text.starts_with("--")) {
            out.push('(');
            out.push_str(&text);
            out.push(')');
        } else {
            out.push_str(&text);
        }
    }

    /// A binary node's text and precedence: infix operators with their operands'
    /// precedences, calls for atan2, min and max.
    fn fmt_bin(&self, op: Bin, a: NodeId, b: NodeId, names: &[String]) -> (u8, String) {
        if let Some(name) = op.call_name() {
            let mut t = format!("{name}(");
            self.fmt_prec(a, names, 0, &mut t);
            t.push_str(", ");
            self.fmt_prec(b, names, 0, &mut t);
            t.push(')');
            return (4, t);
        }
        // (precedence, operator, left context, right context)
        let (prec, sym, left, right) = match op {
            Bin::Add => (0, " + ", 0, 1),
            Bin::Sub => (0, " - ", 0, 1),
            Bin::Mul => (1, "*", 1, 2),
            Bin::Div => (1, "/", 1, 2),
            _ => (3, "^", 4, 3),
        };
        let mut t = String::new();
        self.fmt_prec(a, names, left, &mut t);
        t.push_str(sym);
        self.fmt_prec(b, names, right, &mut t);
        (prec, t)
    }
}

/// The float with the fewest significant decimal digits in [lo, hi] (v itself if none is
/// shorter): what a folded constant is shown as.
pub fn shortest_within(v: f64, lo: f64, hi: f64) -> f64 {
    if !(v.is_finite() && lo <= v && v <= hi) {
        return v;
    }
    for digits in 1..17 {
        if let Ok(w) = format!("{:.*e}", digits - 1, v).parse::<f64>()
            && lo <= w
            && w <= hi
        {
            return w;
        }
    }
    v
}

fn fmt_num(v: f64) -> String {
    if v == std::f64::consts::PI {
        return "pi".into();
    }
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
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

#[cfg(test)]
mod tests {
    use super::*;

    fn scope2() -> Scope {
        Scope {
            states: vec!["x1".into(), "x2".into()],
            params: vec![("k".into(), 3.0)],
        }
    }

    #[test]
    fn unknown_name_lists_states() {
        let mut g = Graph::new();
        let e = g.parse("x1 + x3", &scope2()).unwrap_err();
        assert_eq!(e.span, 5..7);
        assert!(
            e.message
                .contains("unknown name `x3`; the states are x1, x2")
        );
    }

    #[test]
    fn a_rounded_fold_prints_its_shortest_decimal_not_its_float_digits() {
        // d/dx2 of 0.1·x2³ is 0.1·3·x2² = 0.30000000000000004·x2² in floats; it reads 0.3.
        let mut g = Graph::new();
        let e = g.parse("0.1*x2^3", &scope2()).unwrap();
        let d = g.diff(e, 1);
        let names = vec!["x1".to_string(), "x2".to_string()];
        assert_eq!(g.display(d, &names), "0.3*x2^2");
        // Exact constants keep every digit they have.
        let e = g.parse("0.30000000000000004*x1", &scope2()).unwrap();
        assert_eq!(g.display(e, &names), "0.30000000000000004*x1");
        assert_eq!(
            shortest_within(0.30000000000000004, 0.3, 0.30000000000000004),
            0.3
        );
    }

    #[test]
    fn cse_shares_identical_subexpressions() {
        let mut g = Graph::new();
        let a = g.parse("sin(x1)*x2", &scope2()).unwrap();
        let b = g.parse("x2*sin(x1)", &scope2()).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn derivative_prints_simplified() {
        let mut g = Graph::new();
        let e = g.parse("x2^2 - 6*x2", &scope2()).unwrap();
        let d = g.diff(e, 1);
        let names = scope2().states;
        assert_eq!(g.display(d, &names), "2*x2 - 6");
        let d0 = g.diff(e, 0);
        assert_eq!(g.as_const(d0), Some(0.0));
    }

    #[test]
    fn params_fold_to_constants() {
        let mut g = Graph::new();
        let e = g.parse("k*2", &scope2()).unwrap();
        assert_eq!(g.as_const(e), Some(6.0));
    }

    #[test]
    fn display_round_trips_through_parser() {
        let names = scope2().states;
        for src in [
            "-(x1 - x2)^2",
            "x1/(x2*x1)",
            "2^x1^x2",
            "-x1^2",
            "x1 - (x2 - x1)",
            "(-2)^x1",
        ] {
            let mut g = Graph::new();
            let e = g.parse(src, &scope2()).unwrap();
            let printed = g.display(e, &names);
            let mut g2 = Graph::new();
            let e2 = g2.parse(&printed, &scope2()).unwrap();
            for x in [[0.3, 0.7], [1.5, -0.2]] {
                let (a, b) = (g.eval(e, &x), g2.eval(e2, &x));
                assert!(
                    (a - b).abs() <= 1e-12 * a.abs().max(1.0) || (a.is_nan() && b.is_nan()),
                    "{src} -> {printed}"
                );
            }
        }
    }
}
