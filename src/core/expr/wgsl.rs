//! The DAG as WGSL: the nodes a set of outputs needs, one `let` per node in id order
//! (children before parents, so shared subexpressions are computed once), in f32. This is
//! the expression half of the GPU heatmap's shader (`analysis::wgsl` writes the rest).
//!
//! Every operation means what [`super::eval_un`] and [`super::eval_bin`] mean in f64, up to
//! f32 rounding and the accuracy WGSL allows its built-ins: `pow` is written for negative
//! bases with integer exponents, `tanh` without overflow, sign(0) = 0 and step(0) = ½.
//! Where the f64 value is NaN the f32 one is not promised to be (WGSL lets an
//! implementation assume there are none); the CPU map stays the reference for that.

use std::fmt::Write;

use super::compile::reachable;
use super::graph::{Bin, Graph, Node, NodeId, Un};

/// The helper functions the emitted statements call (`powi_`, `powf_`, `tanh_`, `step_`).
pub(crate) const HELPERS: &str = r#"
fn powi_(a: f32, k: i32) -> f32 {
    var base = a;
    var e = abs(k);
    var r = 1.0;
    loop {
        if (e == 0) { break; }
        if ((e & 1) == 1) { r = r * base; }
        base = base * base;
        e = e >> 1u;
    }
    return select(r, 1.0 / r, k < 0);
}

fn powf_(a: f32, b: f32) -> f32 {
    if (a > 0.0) { return pow(a, b); }
    if (a == 0.0) {
        if (b > 0.0) { return 0.0; }
        if (b == 0.0) { return 1.0; }
        return bitcast<f32>(0x7f800000u);
    }
    if (b == round(b) && abs(b) < 16777216.0) {
        let m = pow(-a, b);
        return select(m, -m, (i32(b) & 1) == 1);
    }
    return bitcast<f32>(0x7fc00000u);
}

fn tanh_(a: f32) -> f32 {
    let e = exp(-2.0 * abs(a));
    return sign(a) * (1.0 - e) / (1.0 + e);
}

fn step_(a: f32) -> f32 {
    return select(select(0.0, 0.5, a == 0.0), 1.0, a > 0.0);
}
"#;

/// Statements computing `outputs`, and the WGSL expression naming each output.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Emitted {
    /// `let tK = …;` lines, one per needed node that is neither a constant nor a variable.
    pub body: String,
    /// For each output, in order: a `tK`, a constant's or the variable's expression.
    pub outputs: Vec<String>,
    /// The constants' values, in the order of their indices in `Names::constant`.
    pub constants: Vec<f64>,
}

/// How the emitted statements name the leaves.
pub(crate) struct Names<'a> {
    /// The WGSL expression of variable `i` (for example `x[0]`).
    pub var: &'a dyn Fn(u32) -> String,
    /// The WGSL expression of the `k`-th constant (for example `inputs[k]`), or None to
    /// write constants as [`literal`]s. Reading them from a buffer keeps the shader's text
    /// the same when only a parameter's value changes (no new pipeline while a slider moves).
    pub constant: Option<&'a dyn Fn(usize) -> String>,
}

/// Emits the nodes `outputs` need, the statements indented by `indent`.
pub(crate) fn emit(graph: &Graph, outputs: &[NodeId], names: &Names<'_>, indent: &str) -> Emitted {
    let mut constants = Vec::new();
    let needed = reachable(graph, outputs);
    let mut name: Vec<String> = vec![String::new(); graph.len()];
    let mut body = String::new();
    for id in (0..graph.len()).filter(|&id| needed[id]) {
        let arg = |a: NodeId| name[a as usize].clone();
        let value = match graph.node(id as NodeId) {
            Node::Const(v) => {
                name[id] = match names.constant {
                    Some(c) => {
                        constants.push(v);
                        c(constants.len() - 1)
                    }
                    None => literal(v),
                };
                continue;
            }
            Node::Var(i) => {
                name[id] = (names.var)(i);
                continue;
            }
            Node::Un(op, a) => unary(op, &arg(a)),
            Node::Bin(op, a, b) => binary(op, &arg(a), &arg(b)),
            Node::PowI(a, k) => format!("powi_({}, {k})", arg(a)),
        };
        name[id] = format!("t{id}");
        // Writing to a String cannot fail.
        let _ = writeln!(body, "{indent}let t{id}: f32 = {value};");
    }
    Emitted {
        body,
        outputs: outputs.iter().map(|&o| name[o as usize].clone()).collect(),
        constants,
    }
}

/// An f64 constant as an f32 WGSL literal: rounded to f32 (beyond its range ±∞, below
/// its normal range 0, the way GPUs flush subnormals), non-finite values by their bits.
pub fn literal(v: f64) -> String {
    let f = v as f32;
    if f.is_nan() {
        return "bitcast<f32>(0x7fc00000u)".into();
    }
    if f.is_infinite() {
        let bits = if f > 0.0 {
            "0x7f800000u"
        } else {
            "0xff800000u"
        };
        return format!("bitcast<f32>({bits})");
    }
    let f = if f.abs() < f32::MIN_POSITIVE {
        0.0f32.copysign(f)
    } else {
        f
    };
    // `{:e}` is the shortest text that reads back as this f32; a negative one is wrapped so
    // that it reads as one operand.
    if f.is_sign_negative() {
        format!("({f:e}f)")
    } else {
        format!("{f:e}f")
    }
}

fn unary(op: Un, a: &str) -> String {
    match op {
        Un::Neg => format!("-({a})"),
        Un::Sin => format!("sin({a})"),
        Un::Cos => format!("cos({a})"),
        Un::Tan => format!("tan({a})"),
        Un::Exp => format!("exp({a})"),
        Un::Ln => format!("log({a})"),
        Un::Sqrt => format!("sqrt({a})"),
        Un::Abs => format!("abs({a})"),
        Un::Sign => format!("sign({a})"),
        Un::Tanh => format!("tanh_({a})"),
        Un::Sinh => format!("sinh({a})"),
        Un::Cosh => format!("cosh({a})"),
        Un::Atan => format!("atan({a})"),
        Un::Sat => format!("clamp({a}, -1.0, 1.0)"),
        Un::Step => format!("step_({a})"),
    }
}

fn binary(op: Bin, a: &str, b: &str) -> String {
    match op {
        Bin::Add => format!("({a} + {b})"),
        Bin::Sub => format!("({a} - {b})"),
        Bin::Mul => format!("({a} * {b})"),
        Bin::Div => format!("({a} / {b})"),
        Bin::Pow => format!("powf_({a}, {b})"),
        Bin::Atan2 => format!("atan2({a}, {b})"),
        Bin::Min => format!("min({a}, {b})"),
        Bin::Max => format!("max({a}, {b})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::expr::Scope;

    #[test]
    fn shared_subexpressions_are_one_let() {
        let scope = Scope {
            states: vec!["x1".into(), "x2".into()],
            params: vec![("k".into(), 2.5)],
            uncertain: vec![],
        };
        let mut g = Graph::new();
        let a = g.parse("sin(x1 * x2) + k * sin(x1 * x2)", &scope).unwrap();
        let b = g.parse("x1^3 / x2", &scope).unwrap();
        let var = |i: u32| format!("x[{i}]");
        let literals = Names {
            var: &var,
            constant: None,
        };
        let e = emit(&g, &[a, b], &literals, "  ");
        assert_eq!(e.body.matches("sin(").count(), 1, "{}", e.body);
        assert!(e.body.contains("powi_(x[0], 3)"), "{}", e.body);
        assert!(e.body.contains("2.5e0f"), "{}", e.body);
        assert_eq!(e.outputs.len(), 2);
        assert!(e.outputs.iter().all(|o| o.starts_with('t')));
        assert!(e.constants.is_empty());
        // Constants from a buffer: the text does not hold the parameter's value.
        let constant = |k: usize| format!("c[{k}]");
        let buffered = Names {
            var: &var,
            constant: Some(&constant),
        };
        let e = emit(&g, &[a, b], &buffered, "  ");
        assert_eq!(e.constants, vec![2.5]);
        assert!(
            e.body.contains("c[0]") && !e.body.contains("2.5"),
            "{}",
            e.body
        );
    }

    #[test]
    fn literals_are_f32_text() {
        assert_eq!(literal(1.0), "1e0f");
        assert_eq!(literal(-0.125), "(-1.25e-1f)");
        assert_eq!(literal(1e300), "bitcast<f32>(0x7f800000u)");
        assert_eq!(literal(1e-300), "0e0f");
        assert_eq!(literal(f64::NAN), "bitcast<f32>(0x7fc00000u)");
        assert_eq!(literal(-0.0), "(-0e0f)");
        assert_eq!(
            literal(0.1).trim_end_matches('f').parse::<f32>(),
            Ok(0.1f32)
        );
    }
}
