//! A hash-consed expression DAG: simplifying constructors, symbolic differentiation and
//! readable printing. Structurally equal subexpressions share one node (CSE for free).
//!
//! - `mod.rs` — the node types, [`Scope`], [`Graph`] and its constructors (hash-consing);
//! - `fold` — simplification as nodes are built: constant folding and the 0/1 identities;
//! - `lower` — from a parsed AST to nodes ([`Graph::lower`], [`Graph::parse`]);
//! - `diff` — symbolic differentiation ([`Graph::diff`]);
//! - `display` — readable printing ([`Graph::display`]);
//! - `eval` — evaluation at a point and every function's floating-point semantics.

use std::collections::HashMap;

use crate::core::expr::interval::Interval;

mod diff;
mod display;
mod eval;
mod fold;
mod lower;

pub use eval::{describe_non_finite, eval_bin, eval_un, nan_max, nan_min, sign, step};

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
    pub(crate) fn callable(name: &str) -> Option<Un> {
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
    /// Uncertain parameters: `uncertain[j]` becomes `Var(states.len() + j)`, an input after
    /// the states (a name here shadows the same name in `params`).
    pub uncertain: Vec<String>,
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
    pub(crate) fn const_enclosure(&self, id: NodeId) -> Option<Interval> {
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
    pub(crate) fn enclosed_constant(&mut self, v: f64, exact: Interval) -> NodeId {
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
    pub(crate) fn as_const(&self, id: NodeId) -> Option<f64> {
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
    pub(crate) fn var(&mut self, i: u32) -> NodeId {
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
    pub(crate) fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.bin(Bin::Sub, a, b)
    }
    /// `a * b`
    pub(crate) fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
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
}

#[cfg(test)]
mod tests {
    use super::display::shortest_within;
    use super::*;

    fn scope2() -> Scope {
        Scope {
            states: vec!["x1".into(), "x2".into()],
            params: vec![("k".into(), 3.0)],
            uncertain: vec![],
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
