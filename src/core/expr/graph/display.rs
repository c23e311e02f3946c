//! Printing expressions readably: precedence-aware parentheses and the shortest decimal of
//! each folded constant.

use super::{Bin, Graph, Node, NodeId, Un};

impl Graph {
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
pub(super) fn shortest_within(v: f64, lo: f64, hi: f64) -> f64 {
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
