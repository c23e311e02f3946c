//! The emitter every language shares: the `Syntax` a language supplies, the body (one local
//! per step), operands and literals, the libm calls the law makes, the pieces of a source.

use super::law::{Arg, Law, Step};
use crate::core::expr::{Bin, Un};

/// The syntax of one language.
pub(super) trait Syntax {
    /// NaN, +∞ and −∞ (parenthesised where a sign needs it).
    fn non_finite(&self) -> [&'static str; 3];
    /// A finite number from its digits, `float_literal`'s.
    fn number(&self, digits: String) -> String {
        digits
    }
    /// A float literal; a negative one is in parentheses, so that an operator never meets
    /// two signs and a method call applies to the number, not its negation.
    fn literal(&self, v: f64) -> String {
        let [nan, inf, neg_inf] = self.non_finite();
        if v.is_nan() {
            nan.into()
        } else if v.is_infinite() {
            String::from(if v > 0.0 { inf } else { neg_inf })
        } else if v.is_sign_negative() {
            format!("({})", self.number(float_literal(v)))
        } else {
            self.number(float_literal(v))
        }
    }
    fn state(&self, i: usize) -> String;
    fn param(&self, name: &str) -> String {
        format!("p_{name}")
    }
    fn un(&self, op: Un, a: &str) -> String;
    fn bin(&self, op: Bin, a: &str, b: &str) -> String;
    fn powi(&self, a: &str, k: i32) -> String {
        format!("cl_powi({a}, {k})")
    }
    fn hypot(&self, a: &str, b: &str) -> String;
    fn greater(&self, a: &str, b: &str) -> String {
        format!("cl_greater({a}, {b})")
    }
    fn local(&self, name: &str, value: &str) -> String;
}

/// A float literal that reads back as the same double.
fn float_literal(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

/// An operand in a language.
pub(super) fn operand(law: &Law, syn: &dyn Syntax, a: Arg) -> String {
    match a {
        Arg::X(i) => syn.state(i),
        Arg::C(v) => syn.literal(v),
        Arg::P(k, _) => syn.param(&law.params[k].0),
        Arg::T(k) => format!("t{k}"),
    }
}

/// The body: one local per step, named `tK`, in order.
pub(super) fn body(law: &Law, syn: &dyn Syntax) -> String {
    let arg = |a: Arg| operand(law, syn, a);
    let mut out = String::new();
    for (k, step) in law.tape.steps.iter().enumerate() {
        let value = match *step {
            Step::Un(op, a) => syn.un(op, &arg(a)),
            Step::Bin(op, a, b) => syn.bin(op, &arg(a), &arg(b)),
            Step::PowI(a, e) => syn.powi(&arg(a), e),
            Step::Hypot(a, b) => syn.hypot(&arg(a), &arg(b)),
            Step::Greater(a, b) => syn.greater(&arg(a), &arg(b)),
        };
        out.push_str(&syn.local(&format!("t{k}"), &value));
    }
    out
}

/// A unary operation that is a C library (libm) call: its C name and Rust's f64 method.
pub(super) fn libm_un(op: Un) -> Option<(&'static str, &'static str)> {
    Some(match op {
        Un::Sin => ("sin", "sin"),
        Un::Cos => ("cos", "cos"),
        Un::Tan => ("tan", "tan"),
        Un::Exp => ("exp", "exp"),
        Un::Ln => ("log", "ln"),
        Un::Tanh => ("tanh", "tanh"),
        Un::Sinh => ("sinh", "sinh"),
        Un::Cosh => ("cosh", "cosh"),
        Un::Atan => ("atan", "atan"),
        _ => return None,
    })
}

/// The libm functions the law calls: (C name, Rust method, arity), each once.
pub(super) fn libm_calls(
    law: &Law,
) -> std::collections::BTreeSet<(&'static str, &'static str, u8)> {
    law.tape
        .steps
        .iter()
        .filter_map(|s| match *s {
            Step::Un(op, _) => libm_un(op).map(|(c, r)| (c, r, 1)),
            Step::Bin(Bin::Pow, ..) => Some(("pow", "powf", 2)),
            Step::Bin(Bin::Atan2, ..) => Some(("atan2", "atan2", 2)),
            Step::Hypot(..) => Some(("hypot", "hypot", 2)),
            _ => None,
        })
        .collect()
}

/// Why every libm call goes through a barrier (C and Rust).
pub(super) const BARRIER_NOTE: &str = "libm's functions behind an optimisation barrier: a compiler that saw through an operand could rewrite a call (pow(2, x) as exp2(x), sin(-x) as -sin(x)) into one that rounds differently";

/// Whether the law calls hypot (Python then needs the C library's, through ctypes).
pub(super) fn uses_hypot(law: &Law) -> bool {
    law.tape.steps.iter().any(|s| matches!(s, Step::Hypot(..)))
}

/// The pieces of one language's source.
pub(super) struct Code<'a> {
    pub(super) head: Vec<String>,
    pub(super) name: &'a str,
    pub(super) locals: String,
    pub(super) h: String,
    pub(super) up: Vec<String>,
    pub(super) um: Vec<String>,
    pub(super) eps: Option<f64>,
}
