//! The C99 target: its syntax, the `volatile` libm wrappers and the source around the body.

use std::fmt::Write as _;

use super::emit::{BARRIER_NOTE, Code, Syntax, libm_calls, libm_un};
use super::law::Law;
use crate::core::expr::{Bin, Un};

pub(super) struct C;

impl Syntax for C {
    fn non_finite(&self) -> [&'static str; 3] {
        ["NAN", "INFINITY", "(-INFINITY)"]
    }
    fn state(&self, i: usize) -> String {
        format!("x[{i}]")
    }
    fn un(&self, op: Un, a: &str) -> String {
        if let Some((f, _)) = libm_un(op) {
            return format!("cl_{f}({a})");
        }
        let f = match op {
            Un::Neg => return format!("-{a}"),
            Un::Sqrt => "sqrt",
            Un::Abs => "fabs",
            Un::Sign => "cl_sign",
            Un::Sat => "cl_sat",
            _ => "cl_step",
        };
        format!("{f}({a})")
    }
    fn bin(&self, op: Bin, a: &str, b: &str) -> String {
        match op {
            Bin::Add => format!("{a} + {b}"),
            Bin::Sub => format!("{a} - {b}"),
            Bin::Mul => format!("{a} * {b}"),
            Bin::Div => format!("{a} / {b}"),
            Bin::Pow => format!("cl_pow({a}, {b})"),
            Bin::Atan2 => format!("cl_atan2({a}, {b})"),
            Bin::Min => format!("cl_min({a}, {b})"),
            Bin::Max => format!("cl_max({a}, {b})"),
        }
    }
    fn hypot(&self, a: &str, b: &str) -> String {
        format!("cl_hypot({a}, {b})")
    }
    fn local(&self, name: &str, value: &str) -> String {
        format!("    const double {name} = {value};\n")
    }
}

/// The C wrappers of the law's libm calls, each reading its operands through `volatile`.
fn c_libm_helpers(law: &Law) -> String {
    let mut s = format!("/* {BARRIER_NOTE}. */\n");
    for (c, _, arity) in libm_calls(law) {
        let _ = if arity == 1 {
            writeln!(
                s,
                "static inline double cl_{c}(double a) {{ volatile double va = a; return {c}(va); }}"
            )
        } else {
            writeln!(
                s,
                "static inline double cl_{c}(double a, double b) {{ volatile double va = a, vb = b; return {c}(va, vb); }}"
            )
        };
    }
    s
}

pub(super) fn c_source(law: &Law, code: &Code) -> String {
    let name = code.name;
    let mut s = String::from("/*\n");
    for l in &code.head {
        let _ = writeln!(s, " * {}", l.replace("*/", "* /"));
    }
    let _ = writeln!(
        s,
        " *\n * Interface: void {name}(const double *x, double *u); x has {} entries, u gets {}.\n * C99, <math.h> only (link with -lm).\n */\n#include <float.h>\n#include <math.h>\n\n#if defined(__clang__)\n#pragma STDC FP_CONTRACT OFF\n#elif defined(__GNUC__)\n#pragma GCC optimize (\"fp-contract=off\")\n#endif\n#if !defined(FLT_EVAL_METHOD) || FLT_EVAL_METHOD != 0\n#error \"this controller needs double evaluated in double (FLT_EVAL_METHOD == 0)\"\n#endif\n#ifdef __FAST_MATH__\n#error \"this controller must not be compiled with -ffast-math\"\n#endif\n",
        law.n, law.m
    );
    for (k, v) in &law.params {
        let _ = writeln!(s, "static const double {} = {};", C.param(k), C.literal(*v));
    }
    s.push_str(
        "\nstatic inline double cl_sign(double a) { return a > 0.0 ? 1.0 : (a < 0.0 ? -1.0 : a * 0.0); }\n\
         static inline double cl_step(double a) { return a > 0.0 ? 1.0 : (a < 0.0 ? 0.0 : (a == 0.0 ? 0.5 : a)); }\n\
         static inline double cl_sat(double a) { return a != a ? a : (a < -1.0 ? -1.0 : (a > 1.0 ? 1.0 : a)); }\n\
         static inline double cl_min(double a, double b) { return (a != a || b != b) ? NAN : (a < b ? a : (b < a ? b : (signbit(a) ? a : b))); }\n\
         static inline double cl_max(double a, double b) { return (a != a || b != b) ? NAN : (a > b ? a : (b > a ? b : (signbit(a) ? b : a))); }\n\
         static inline double cl_greater(double a, double b) { return b > a ? b : a; }\n\
         static inline double cl_powi(double a, int k) {\n\
         \x20   if (k == 2) return a * a;\n\
         \x20   if (k == 3) return a * a * a;\n\
         \x20   unsigned int e = k < 0 ? -(unsigned int)k : (unsigned int)k;\n\
         \x20   double r = 1.0, b = a;\n\
         \x20   while (e) { if (e & 1u) r *= b; b *= b; e >>= 1; }\n\
         \x20   return k < 0 ? 1.0 / r : r;\n\
         }\n",
    );
    s.push_str(&c_libm_helpers(law));
    s.push('\n');
    let _ = writeln!(s, "void {name}(const double *x, double *u) {{");
    // A law need not read x, every parameter or every helper; no warnings for those.
    s.push_str("    (void)x;\n    (void)cl_sign; (void)cl_step; (void)cl_sat; (void)cl_min; (void)cl_max; (void)cl_greater; (void)cl_powi;\n");
    for (k, _) in &law.params {
        let _ = writeln!(s, "    (void){};", C.param(k));
    }
    s.push_str(&code.locals);
    let _ = writeln!(s, "    const double h = {};", code.h);
    match code.eps {
        None => {
            s.push_str("    if (h > 0.0) {\n");
            for (j, e) in code.up.iter().enumerate() {
                let _ = writeln!(s, "        u[{j}] = {e};");
            }
            s.push_str("    } else {\n");
            for (j, e) in code.um.iter().enumerate() {
                let _ = writeln!(s, "        u[{j}] = {e};");
            }
            s.push_str("    }\n");
        }
        Some(eps) => {
            let _ = writeln!(s, "    const double sv = h / {};", C.literal(eps));
            s.push_str("    const double phi = sv >= 1.0 ? 1.0 : (sv <= -1.0 ? -1.0 : 0.5 * sv * (3.0 - sv * sv));\n");
            s.push_str("    const double wp = 0.5 * (1.0 + phi), wm = 0.5 * (1.0 - phi);\n");
            for (j, (p, m)) in code.up.iter().zip(&code.um).enumerate() {
                let _ = writeln!(s, "    u[{j}] = wp * {p} + wm * {m};");
            }
        }
    }
    s.push_str("}\n");
    s
}
