//! The Rust target: its syntax, the `black_box` libm wrappers and the source around the body.

use std::fmt::Write as _;

use super::emit::{BARRIER_NOTE, Code, Syntax, libm_calls, libm_un};
use super::law::Law;
use crate::core::expr::{Bin, Un};

pub(super) struct Rust;

impl Syntax for Rust {
    fn non_finite(&self) -> [&'static str; 3] {
        ["f64::NAN", "f64::INFINITY", "f64::NEG_INFINITY"]
    }
    fn number(&self, digits: String) -> String {
        format!("{digits}_f64")
    }
    fn state(&self, i: usize) -> String {
        format!("x[{i}]")
    }
    fn un(&self, op: Un, a: &str) -> String {
        if let Some((_, f)) = libm_un(op) {
            return format!("cl_{f}({a})");
        }
        match op {
            Un::Neg => format!("-{a}"),
            Un::Sign => format!("cl_sign({a})"),
            Un::Sat => format!("cl_sat({a})"),
            Un::Step => format!("cl_step({a})"),
            // f64's methods carry the expression language's names (sqrt, abs).
            _ => format!("{a}.{}()", op.name()),
        }
    }
    fn bin(&self, op: Bin, a: &str, b: &str) -> String {
        match op {
            Bin::Add => format!("{a} + {b}"),
            Bin::Sub => format!("{a} - {b}"),
            Bin::Mul => format!("{a} * {b}"),
            Bin::Div => format!("{a} / {b}"),
            Bin::Pow => format!("cl_powf({a}, {b})"),
            Bin::Atan2 => format!("cl_atan2({a}, {b})"),
            Bin::Min => format!("cl_min({a}, {b})"),
            Bin::Max => format!("cl_max({a}, {b})"),
        }
    }
    fn hypot(&self, a: &str, b: &str) -> String {
        format!("cl_hypot({a}, {b})")
    }
    fn local(&self, name: &str, value: &str) -> String {
        format!("    let {name}: f64 = {value};\n")
    }
}

/// The Rust wrappers of the law's libm calls, each taking its operands through `black_box`.
fn rust_libm_helpers(law: &Law) -> String {
    let mut s = format!("// {BARRIER_NOTE}.\n");
    for (_, r, arity) in libm_calls(law) {
        let _ = if arity == 1 {
            writeln!(
                s,
                "fn cl_{r}(a: f64) -> f64 {{ std::hint::black_box(a).{r}() }}"
            )
        } else {
            writeln!(
                s,
                "fn cl_{r}(a: f64, b: f64) -> f64 {{ std::hint::black_box(a).{r}(std::hint::black_box(b)) }}"
            )
        };
    }
    s
}

pub(super) fn rust_source(law: &Law, code: &Code) -> String {
    let name = code.name;
    let mut s = String::new();
    for l in &code.head {
        let _ = writeln!(s, "// {l}");
    }
    let _ = writeln!(
        s,
        "//\n// Interface: pub fn {name}(x: &[f64; {n}]) -> [f64; {m}]. Rust, std only.\n",
        n = law.n,
        m = law.m
    );
    for (k, v) in &law.params {
        let _ = writeln!(
            s,
            "#[allow(non_upper_case_globals, dead_code, unused_parens)]\npub const {}: f64 = {};",
            Rust.param(k),
            Rust.literal(*v)
        );
    }
    s.push_str(
        "\nfn cl_sign(a: f64) -> f64 { if a > 0.0 { 1.0 } else if a < 0.0 { -1.0 } else { a * 0.0 } }\n\
         fn cl_step(a: f64) -> f64 { if a > 0.0 { 1.0 } else if a < 0.0 { 0.0 } else if a == 0.0 { 0.5 } else { a } }\n\
         fn cl_sat(a: f64) -> f64 { if a.is_nan() { a } else { a.clamp(-1.0, 1.0) } }\n\
         fn cl_powi(a: f64, k: i32) -> f64 { match k { 2 => a * a, 3 => a * a * a, _ => a.powi(k) } }\n\
         fn cl_min(a: f64, b: f64) -> f64 { if a.is_nan() || b.is_nan() { f64::NAN } else if a < b { a } else if b < a { b } else if a.is_sign_negative() { a } else { b } }\n\
         fn cl_max(a: f64, b: f64) -> f64 { if a.is_nan() || b.is_nan() { f64::NAN } else if a > b { a } else if b > a { b } else if a.is_sign_negative() { b } else { a } }\n\
         fn cl_greater(a: f64, b: f64) -> f64 { if b > a { b } else { a } }\n",
    );
    s.push_str(&rust_libm_helpers(law));
    s.push('\n');
    let _ = writeln!(
        s,
        "#[allow(unused_parens, non_snake_case, clippy::all)]\npub fn {name}(x: &[f64; {}]) -> [f64; {}] {{",
        law.n, law.m
    );
    // Every helper and x are "used" even by a law that needs none of them.
    s.push_str("    let _ = (x, cl_sign as fn(f64) -> f64, cl_step as fn(f64) -> f64, cl_sat as fn(f64) -> f64, cl_powi as fn(f64, i32) -> f64, cl_min as fn(f64, f64) -> f64, cl_max as fn(f64, f64) -> f64, cl_greater as fn(f64, f64) -> f64);\n");
    s.push_str(&code.locals);
    let _ = writeln!(s, "    let h: f64 = {};", code.h);
    match code.eps {
        None => {
            let _ = writeln!(
                s,
                "    if h > 0.0 {{ [{}] }} else {{ [{}] }}",
                code.up.join(", "),
                code.um.join(", ")
            );
        }
        Some(eps) => {
            let _ = writeln!(s, "    let sv = h / {};", Rust.literal(eps));
            s.push_str("    let phi = if sv >= 1.0 { 1.0 } else if sv <= -1.0 { -1.0 } else { 0.5 * sv * (3.0 - sv * sv) };\n");
            s.push_str("    let (wp, wm) = (0.5 * (1.0 + phi), 0.5 * (1.0 - phi));\n");
            let terms: Vec<String> = code
                .up
                .iter()
                .zip(&code.um)
                .map(|(p, m)| format!("wp * {p} + wm * {m}"))
                .collect();
            let _ = writeln!(s, "    [{}]", terms.join(", "));
        }
    }
    s.push_str("}\n");
    s
}
