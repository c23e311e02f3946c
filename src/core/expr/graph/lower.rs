//! From a parsed AST to graph nodes: names resolved against a [`Scope`], calls checked,
//! non-finite constants reported with their span.

use super::eval::describe_non_finite;
use super::{Bin, Graph, Node, NodeId, Scope, Un};
use crate::core::expr::interval::Interval;
use crate::core::expr::parse::{Ast, BinaryOp, ParseError};

impl Graph {
    /// Lowers a parsed AST, resolving names against `scope`.
    pub fn lower(&mut self, ast: &Ast, scope: &Scope) -> Result<NodeId, ParseError> {
        Ok(match ast {
            Ast::Num(v) => self.constant(*v),
            Ast::Name(name, span) => {
                if let Some(i) = scope.states.iter().position(|s| s == name) {
                    self.var(i as u32)
                } else if let Some(j) = scope.uncertain.iter().position(|s| s == name) {
                    self.var((scope.states.len() + j) as u32)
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
    pub(crate) fn non_finite_constant(&self, roots: &[NodeId]) -> Option<f64> {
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
        let ast = crate::core::expr::parse::parse(src)?;
        self.lower(&ast, scope)
    }
}
