//! Controller code: the switched law u(x) of a scenario as a self-contained function in C99
//! (`<math.h>` only), Python (the standard library only) or Rust (std only). It evaluates H,
//! takes u⁺ where H > 0 and u⁻ elsewhere (or, with ε, the regularised blend of
//! `sim::transition`), as the tool's point evaluator does: the code is generated from the
//! [`System`]'s own compiled graph (parameters folded into its constants, its identities
//! applied), one local per operation in the order `Program` evaluates them, and for the
//! automatic H the arithmetic of `Norm::mu` (the weight's transform, the closed form with
//! its hypot) step by step. Each operation keeps the tool's floating-point semantics
//! (sign(0) = 0, step(0) = ½, sat, min/max with NaN and −0 < +0, powi by repeated squaring,
//! the same libm functions, no fused multiply-add, NaN instead of exceptions in Python), so
//! the exported law is the tool's bit for bit; `tests/it/codegen.rs` checks it.

use std::fmt::Write as _;

use crate::core::expr::{Bin, Graph, Node, NodeId, Un, eval_bin};
use crate::core::model::measure::{Norm, NormKind};
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;

/// A target language.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lang {
    /// C99 with `<math.h>`: `void NAME(const double *x, double *u)`.
    C,
    /// Python 3 with `math`: `def NAME(x) -> list`.
    Python,
    /// Rust with std: `pub fn NAME(x: &[f64; N]) -> [f64; M]`.
    Rust,
}

impl Lang {
    /// Every language, in menu order.
    pub const ALL: [Lang; 3] = [Lang::C, Lang::Python, Lang::Rust];

    /// The CLI's name.
    pub fn as_str(self) -> &'static str {
        match self {
            Lang::C => "c",
            Lang::Python => "python",
            Lang::Rust => "rust",
        }
    }

    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            Lang::C => "c",
            Lang::Python => "py",
            Lang::Rust => "rs",
        }
    }
}

impl std::str::FromStr for Lang {
    type Err = CodegenError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Lang::ALL
            .into_iter()
            .find(|l| l.as_str() == s.trim().to_ascii_lowercase())
            .ok_or_else(|| CodegenError::Lang(s.to_string()))
    }
}

/// Why no code could be generated.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// The scenario does not compile.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// Not a language this generator writes.
    #[error("unknown language `{0}`; the languages are c, python and rust")]
    Lang(String),
    /// The automatic H has no closed form (μ2 for n ≥ 3 is an eigenvalue).
    #[error(
        "the automatic H = μ2(∂f/∂x) + c̄ has no closed form for {0} states; give `switching` as an expression to export a controller"
    )]
    NoClosedForm(usize),
    /// A function name that is not an identifier.
    #[error(
        "`{0}` cannot name the function: use letters, digits and _ starting with a letter, and no keyword of C, Python or Rust or name the generated code uses (x, u, h, p_*, t<N>, cl_*)"
    )]
    Name(String),
    /// ε must be positive.
    #[error("the regularisation width ε must be a positive number, not {0}")]
    Epsilon(f64),
}

/// What to generate besides the law itself.
#[derive(Debug, Clone)]
pub struct ControllerOptions {
    /// The function's name.
    pub name: String,
    /// The regularised law with boundary layer |H| < ε instead of the switch.
    pub regularized_eps: Option<f64>,
    /// Lines of the header comment after the generated ones (the certificate's verdict,
    /// the date of generation).
    pub notes: Vec<String>,
}

impl Default for ControllerOptions {
    fn default() -> Self {
        Self {
            name: "controller".into(),
            regularized_eps: None,
            notes: Vec::new(),
        }
    }
}

/// An operand of the generated code.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Arg {
    /// State x_i.
    X(usize),
    /// A constant, written as a literal.
    C(f64),
    /// A constant of the tool's graph whose bits are those of parameter k's value (the
    /// second field) alone, written by the parameter's name.
    P(usize, f64),
    /// The local of step k.
    T(usize),
}

/// One step of the generated code: each is the tool's operation of the same name, with its
/// floating-point semantics (the functions of `expr::graph`, `Program`'s powi, `f64::hypot`).
#[derive(Debug, Clone, Copy)]
enum Step {
    Un(Un, Arg),
    Bin(Bin, Arg, Arg),
    PowI(Arg, i32),
    /// `a.hypot(b)`: libm's hypot (μ2's closed form for n = 2).
    Hypot(Arg, Arg),
    /// `if b > a { b } else { a }`: the branch search of μ1/μ∞ beyond n = 8.
    Greater(Arg, Arg),
}

/// The law's steps in evaluation order.
#[derive(Debug, Default)]
struct Tape {
    steps: Vec<Step>,
}

impl Arg {
    /// The value of a constant operand.
    fn constant(self) -> Option<f64> {
        match self {
            Arg::C(v) | Arg::P(_, v) => Some(v),
            Arg::X(_) | Arg::T(_) => None,
        }
    }
}

impl Tape {
    fn push(&mut self, s: Step) -> Arg {
        self.steps.push(s);
        Arg::T(self.steps.len() - 1)
    }

    /// A binary step of the measure's arithmetic; two literals fold (these operations are
    /// correctly rounded, so the literal is the value the step would compute).
    fn bin(&mut self, op: Bin, a: Arg, b: Arg) -> Arg {
        match (a.constant(), b.constant()) {
            (Some(x), Some(y)) if !matches!(op, Bin::Pow | Bin::Atan2) => {
                Arg::C(eval_bin(op, x, y))
            }
            _ => self.push(Step::Bin(op, a, b)),
        }
    }

    fn abs(&mut self, a: Arg) -> Arg {
        match a.constant() {
            Some(x) => Arg::C(x.abs()),
            None => self.push(Step::Un(Un::Abs, a)),
        }
    }

    /// The graph's nodes that `roots` need, one step per operation node in id order
    /// (operands have smaller ids), as `Program` evaluates them; returns each root's operand.
    fn lower(&mut self, graph: &Graph, roots: &[NodeId], params: &[(String, f64)]) -> Vec<Arg> {
        let reach = reachable(graph, roots);
        let mut arg = vec![Arg::C(f64::NAN); graph.len()];
        for id in (0..graph.len()).filter(|&id| reach[id]) {
            let of = |a: NodeId| arg[a as usize];
            let value = match graph.node(id as NodeId) {
                Node::Const(v) => param_named(params, v).map_or(Arg::C(v), |k| Arg::P(k, v)),
                Node::Var(i) => Arg::X(i as usize),
                Node::Un(op, a) => self.push(Step::Un(op, of(a))),
                Node::Bin(op, a, b) => self.push(Step::Bin(op, of(a), of(b))),
                Node::PowI(a, k) => self.push(Step::PowI(of(a), k)),
            };
            arg[id] = value;
        }
        roots.iter().map(|&r| arg[r as usize]).collect()
    }
}

/// The nodes the roots depend on.
fn reachable(graph: &Graph, roots: &[NodeId]) -> Vec<bool> {
    let mut need = vec![false; graph.len()];
    let mut stack = roots.to_vec();
    while let Some(id) = stack.pop() {
        if std::mem::replace(&mut need[id as usize], true) {
            continue;
        }
        match graph.node(id) {
            Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
            Node::Bin(_, a, b) => stack.extend([a, b]),
            Node::Const(_) | Node::Var(_) => {}
        }
    }
    need
}

/// The one parameter whose value has the bits of `v`, if exactly one has (never for 0 and
/// ±1, which the graph's derivatives and identities make of their own).
fn param_named(params: &[(String, f64)], v: f64) -> Option<usize> {
    if v == 0.0 || v.abs() == 1.0 {
        return None;
    }
    let mut hits = params
        .iter()
        .enumerate()
        .filter(|(_, (_, p))| p.to_bits() == v.to_bits())
        .map(|(k, _)| k);
    match (hits.next(), hits.next()) {
        (Some(k), None) => Some(k),
        _ => None,
    }
}

/// The law as the tool evaluates it: the steps of u⁺, u⁻ and H in the system's own graph
/// (parameters already folded into its constants), then for the automatic H the measure's
/// arithmetic of `Norm::mu` on the Jacobian, plus c̄.
struct Law {
    n: usize,
    m: usize,
    params: Vec<(String, f64)>,
    tape: Tape,
    h: Arg,
    u_plus: Vec<Arg>,
    u_minus: Vec<Arg>,
}

impl Law {
    fn new(sys: &System) -> Result<Self, CodegenError> {
        let (n, m) = (sys.n, sys.m);
        let params: Vec<(String, f64)> = sys
            .scenario
            .params
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        let sym = sys.symbolic();
        let h_roots: Vec<NodeId> = match sys.typed_h() {
            Some(h) => vec![h],
            None => sym.jac_open.to_vec(),
        };
        let roots: Vec<NodeId> = sym
            .u_plus
            .iter()
            .chain(sym.u_minus)
            .chain(&h_roots)
            .copied()
            .collect();
        let mut tape = Tape::default();
        let args = tape.lower(sym.graph, &roots, &params);
        let (u_plus, rest) = args.split_at(m);
        let (u_minus, h_args) = rest.split_at(m);
        let h = if sys.typed_h().is_some() {
            h_args[0]
        } else {
            let mu = measure(&mut tape, &sys.norm, h_args, n)?;
            tape.bin(Bin::Add, mu, Arg::C(sys.c_bar))
        };
        Ok(Self {
            n,
            m,
            params,
            tape,
            h,
            u_plus: u_plus.to_vec(),
            u_minus: u_minus.to_vec(),
        })
    }
}

/// μ(A) as `Norm::mu` computes it (or, beyond 64 entries, `Evaluator::h`'s branch search):
/// W A W⁻¹ (`Norm::transform`), then the closed form.
fn measure(tape: &mut Tape, norm: &Norm, a: &[Arg], n: usize) -> Result<Arg, CodegenError> {
    let t = transformed(tape, norm, a, n);
    let at = |i: usize, j: usize| t[i * n + j];
    match norm.kind {
        NormKind::One | NormKind::Inf => {
            let col = norm.kind == NormKind::One;
            let off = |k: usize, l: usize| if col { at(l, k) } else { at(k, l) };
            let disc = |tape: &mut Tape, k: usize, ls: &mut dyn Iterator<Item = usize>| {
                ls.fold(at(k, k), |s, l| {
                    let e = tape.abs(off(k, l));
                    tape.bin(Bin::Add, s, e)
                })
            };
            if n == 2 {
                let b0 = disc(tape, 0, &mut std::iter::once(1));
                let b1 = disc(tape, 1, &mut std::iter::once(0));
                return Ok(tape.bin(Bin::Max, b0, b1));
            }
            let sums: Vec<Arg> = (0..n)
                .map(|k| disc(tape, k, &mut (0..n).filter(|&l| l != k)))
                .collect();
            Ok(if n * n <= 64 {
                // mu1 / mu_inf: the NaN-propagating max from −∞.
                sums.into_iter().fold(Arg::C(f64::NEG_INFINITY), |best, s| {
                    tape.bin(Bin::Max, best, s)
                })
            } else {
                // mu_branch_plain: the first strictly greater sum.
                sums[1..]
                    .iter()
                    .fold(sums[0], |best, &s| tape.push(Step::Greater(best, s)))
            })
        }
        NormKind::Two => match n {
            1 => Ok(at(0, 0)),
            2 => {
                let half = Arg::C(0.5);
                let s = tape.bin(Bin::Add, at(0, 0), at(1, 1));
                let mean = tape.bin(Bin::Mul, half, s);
                let d = tape.bin(Bin::Sub, at(0, 0), at(1, 1));
                let hd = tape.bin(Bin::Mul, half, d);
                let o = tape.bin(Bin::Add, at(0, 1), at(1, 0));
                let ho = tape.bin(Bin::Mul, half, o);
                // Two constants: this build's hypot now, as the tool's at run time.
                let r = match (hd.constant(), ho.constant()) {
                    (Some(x), Some(y)) => Arg::C(x.hypot(y)),
                    _ => tape.push(Step::Hypot(hd, ho)),
                };
                Ok(tape.bin(Bin::Add, mean, r))
            }
            _ => Err(CodegenError::NoClosedForm(n)),
        },
    }
}

/// W A W⁻¹ as `Norm::transform` computes it: d_i·a_ij/d_j for a diagonal W (the diagonal
/// too), two row-by-column products summed from 0 for a full one, A itself unweighted.
fn transformed(tape: &mut Tape, norm: &Norm, a: &[Arg], n: usize) -> Vec<Arg> {
    if let Some(d) = norm.diagonal_weights() {
        let mut out = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let p = tape.bin(Bin::Mul, Arg::C(d[i]), a[i * n + j]);
                out.push(tape.bin(Bin::Div, p, Arg::C(d[j])));
            }
        }
        return out;
    }
    let Some((w, w_inv)) = norm.weight() else {
        return a.to_vec();
    };
    let consts = |m: &[f64]| m.iter().map(|&v| Arg::C(v)).collect::<Vec<_>>();
    let wa = matmul(tape, &consts(w), a, n);
    matmul(tape, &wa, &consts(w_inv), n)
}

/// `measure::matmul`: out_ij = ((0 + a_i0·b_0j) + a_i1·b_1j) + …
fn matmul(tape: &mut Tape, a: &[Arg], b: &[Arg], n: usize) -> Vec<Arg> {
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let mut s = Arg::C(0.0);
            for k in 0..n {
                let p = tape.bin(Bin::Mul, a[i * n + k], b[k * n + j]);
                s = tape.bin(Bin::Add, s, p);
            }
            out.push(s);
        }
    }
    out
}

/// The syntax of one language.
trait Syntax {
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

struct C;
struct Python;
struct Rust;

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

impl Syntax for Python {
    fn non_finite(&self) -> [&'static str; 3] {
        ["math.nan", "math.inf", "(-math.inf)"]
    }
    fn state(&self, i: usize) -> String {
        format!("x{i}")
    }
    fn un(&self, op: Un, a: &str) -> String {
        let f = match op {
            Un::Neg => return format!("-{a}"),
            Un::Sin => "_sin",
            Un::Cos => "_cos",
            Un::Tan => "_tan",
            Un::Exp => "_exp",
            Un::Ln => "_ln",
            Un::Sqrt => "_sqrt",
            Un::Abs => "abs",
            Un::Sign => "_sign",
            Un::Tanh => "math.tanh",
            Un::Sinh => "_sinh",
            Un::Cosh => "_cosh",
            Un::Atan => "math.atan",
            Un::Sat => "_sat",
            Un::Step => "_step",
        };
        format!("{f}({a})")
    }
    fn bin(&self, op: Bin, a: &str, b: &str) -> String {
        match op {
            Bin::Add => format!("{a} + {b}"),
            Bin::Sub => format!("{a} - {b}"),
            Bin::Mul => format!("{a} * {b}"),
            Bin::Div => format!("_div({a}, {b})"),
            Bin::Pow => format!("_pow({a}, {b})"),
            Bin::Atan2 => format!("math.atan2({a}, {b})"),
            Bin::Min => format!("_min({a}, {b})"),
            Bin::Max => format!("_max({a}, {b})"),
        }
    }
    fn powi(&self, a: &str, k: i32) -> String {
        format!("_powi({a}, {k})")
    }
    fn hypot(&self, a: &str, b: &str) -> String {
        format!("_hypot({a}, {b})")
    }
    fn greater(&self, a: &str, b: &str) -> String {
        format!("_greater({a}, {b})")
    }
    fn local(&self, name: &str, value: &str) -> String {
        format!("    {name} = {value}\n")
    }
}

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

/// An operand in a language.
fn operand(law: &Law, syn: &dyn Syntax, a: Arg) -> String {
    match a {
        Arg::X(i) => syn.state(i),
        Arg::C(v) => syn.literal(v),
        Arg::P(k, _) => syn.param(&law.params[k].0),
        Arg::T(k) => format!("t{k}"),
    }
}

/// The body: one local per step, named `tK`, in order.
fn body(law: &Law, syn: &dyn Syntax) -> String {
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
fn libm_un(op: Un) -> Option<(&'static str, &'static str)> {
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
fn libm_calls(law: &Law) -> std::collections::BTreeSet<(&'static str, &'static str, u8)> {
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
const BARRIER_NOTE: &str = "libm's functions behind an optimisation barrier: a compiler that saw through an operand could rewrite a call (pow(2, x) as exp2(x), sin(-x) as -sin(x)) into one that rounds differently";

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

/// Whether the law calls hypot (Python then needs the C library's, through ctypes).
fn uses_hypot(law: &Law) -> bool {
    law.tape.steps.iter().any(|s| matches!(s, Step::Hypot(..)))
}

/// Names the generated code uses itself, keywords of the three languages, and the C and
/// Python library names the body calls: a function may not be called any of them.
const RESERVED: &[&str] = &[
    // C
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
    "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict",
    "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union",
    "unsigned", "void", "volatile", "while", "main", "sin", "cos", "tan", "exp", "log", "sqrt",
    "fabs", "tanh", "sinh", "cosh", "atan", "atan2", "pow", "hypot", "signbit", "fmin", "fmax",
    "NAN", "INFINITY", // Python
    "and", "as", "assert", "async", "await", "class", "def", "del", "elif", "except", "finally",
    "from", "global", "import", "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise",
    "try", "with", "yield", "None", "True", "False", "abs", "min", "max", "len", "math", "print",
    "list", "range", "sum", "type", "object", "ctypes", // Rust
    "fn", "let", "mut", "pub", "use", "mod", "impl", "trait", "match", "loop", "move", "ref",
    "self", "Self", "super", "crate", "where", "dyn", "true", "false", "f64", "i32", "usize",
    "box", "priv", "macro", "virtual", "override", "final", "abstract", "become", "unsafe", "gen",
    "std", // The generated code's own names
    "x", "u", "h", "sv", "phi", "wp", "wm",
];

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    let identifier = chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    let generated = name.starts_with("p_")
        || name.starts_with("cl_")
        || ["t", "x"].iter().any(|p| {
            name.len() > 1 && name.starts_with(p) && name[1..].bytes().all(|b| b.is_ascii_digit())
        });
    identifier && !generated && !RESERVED.contains(&name)
}

/// The header comment's lines.
fn header(sys: &System, law: &Law, lang: Lang, opts: &ControllerOptions) -> Vec<String> {
    let sc = &sys.scenario;
    let norm = sys.norm.kind.as_str();
    let mut lines = vec![
        format!(
            "{} — switched controller generated by contraction-lab",
            sc.name
        ),
        format!(
            "norm: mu_{norm}{}, c_bar = {}",
            match (&sc.measure.weights, &sc.measure.metric) {
                (Some(w), _) => format!(" weighted by W = diag({w:?})"),
                (_, Some(p)) => format!(" with metric P = {p:?}"),
                _ => String::new(),
            },
            sys.c_bar
        ),
        format!(
            "H(x) = {}",
            if sys.auto_switching() {
                format!("mu_{norm}(df/dx) + c_bar (automatic)")
            } else {
                sc.switching.clone()
            }
        ),
        format!(
            "u+ = [{}]; u- = [{}]",
            sc.u_plus.as_ref().map_or("0".into(), |v| v.join(", ")),
            sc.u_minus.as_ref().map_or("0".into(), |v| v.join(", "))
        ),
    ];
    lines.push(match opts.regularized_eps {
        None => "u(x) = u+(x) where H(x) > 0, u-(x) elsewhere (Filippov switching)".into(),
        Some(eps) => format!(
            "u(x) = (1+phi)/2 u+ + (1-phi)/2 u-, phi = transition(H/eps), eps = {eps} (regularised)"
        ),
    });
    lines.push(format!(
        "states x = [{}], inputs u = [{}]",
        sc.states.join(", "),
        sc.inputs.join(", ")
    ));
    if !law.params.is_empty() {
        let ps: Vec<String> = law
            .params
            .iter()
            .map(|(k, v)| format!("{k} = {v:?}"))
            .collect();
        lines.push(format!(
            "parameters: {}; contraction-lab folds them into the expressions' constants and so does this code (a constant with the bits of one parameter's value is written by its name)",
            ps.join(", ")
        ));
    }
    lines.extend(exactness(lang, uses_hypot(law)));
    lines.extend(opts.notes.iter().cloned());
    // One comment line each: expressions and names may hold line breaks.
    lines
        .into_iter()
        .map(|l| l.replace(['\n', '\r'], " "))
        .collect()
}

/// What the header claims about the code's arithmetic, and what the claim needs.
fn exactness(lang: Lang, hypot: bool) -> Vec<String> {
    let mut lines = vec![
        "Arithmetic: these steps are contraction-lab's own evaluation of u(x) (its compiled expression graph with its constants folded, parameters included, then H, u+ and u-) in its order, unfused, with its rules for sign/step at 0, sat, min/max (NaN if either is NaN; -0 < +0), x^k by repeated squaring, and the same libm functions. Run against the libm of the contraction-lab that wrote it (its native build on the same platform), it returns that build's u(x) bit for bit, NaN where the tool has NaN (payloads may differ). contraction-lab's tests check this for C, Python and Rust at >= 10000 points per scenario (C_d on both sides of the switching surface, on it, +-0, subnormals, overflow, +-inf, NaN) on x86-64 Linux with glibc; another libm may round the transcendental functions differently.".to_string(),
    ];
    lines.push(match lang {
        Lang::C => "C: C99 or later without -ffast-math, where double is evaluated in double (FLT_EVAL_METHOD == 0) and products are not contracted into fma: the pragmas below turn that off for clang and GCC; elsewhere compile with contraction off (e.g. -ffp-contract=off).".to_string(),
        Lang::Python => format!(
            "Python: math calls the C library's functions; the helpers return what they return where math raises instead{}.",
            if hypot {
                "; hypot is the C library's, through ctypes (math.hypot rounds differently)"
            } else {
                ""
            }
        ),
        Lang::Rust => "Rust: std's f64 methods, which call the platform's libm as contraction-lab's do.".to_string(),
    });
    lines
}

/// Generates the controller of a scenario.
pub fn controller(
    sc: &Scenario,
    lang: Lang,
    opts: &ControllerOptions,
) -> Result<String, CodegenError> {
    controller_for(&System::new(sc)?, lang, opts)
}

/// Generates the controller of a compiled system: the law from the very graph and measure
/// the system evaluates.
pub fn controller_for(
    sys: &System,
    lang: Lang,
    opts: &ControllerOptions,
) -> Result<String, CodegenError> {
    if !valid_name(&opts.name) {
        return Err(CodegenError::Name(opts.name.clone()));
    }
    if let Some(eps) = opts.regularized_eps
        && !(eps > 0.0 && eps.is_finite())
    {
        return Err(CodegenError::Epsilon(eps));
    }
    let law = Law::new(sys)?;
    let head = header(sys, &law, lang, opts);
    let syn: &dyn Syntax = match lang {
        Lang::C => &C,
        Lang::Python => &Python,
        Lang::Rust => &Rust,
    };
    let code = Code {
        head,
        name: &opts.name,
        locals: body(&law, syn),
        h: operand(&law, syn, law.h),
        up: law.u_plus.iter().map(|&a| operand(&law, syn, a)).collect(),
        um: law.u_minus.iter().map(|&a| operand(&law, syn, a)).collect(),
        eps: opts.regularized_eps,
    };
    Ok(match lang {
        Lang::C => c_source(&law, &code),
        Lang::Python => python_source(&law, &code),
        Lang::Rust => rust_source(&law, &code),
    })
}

/// The pieces of one language's source.
struct Code<'a> {
    head: Vec<String>,
    name: &'a str,
    locals: String,
    h: String,
    up: Vec<String>,
    um: Vec<String>,
    eps: Option<f64>,
}

fn c_source(law: &Law, code: &Code) -> String {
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

fn python_source(law: &Law, code: &Code) -> String {
    let name = code.name;
    let mut s = String::new();
    for l in &code.head {
        let _ = writeln!(s, "# {l}");
    }
    let _ = writeln!(
        s,
        "#\n# Interface: {name}(x) takes a sequence of {} numbers and returns a list of {}.\n# Python 3, the standard library only. Every operation returns NaN or inf where\n# the tool does (no exceptions).\nimport math\n",
        law.n, law.m
    );
    for (k, v) in &law.params {
        let _ = writeln!(s, "{} = {}", Python.param(k), Python.literal(*v));
    }
    s.push_str(PYTHON_HELPERS);
    if uses_hypot(law) {
        s.push_str(PYTHON_HYPOT);
    }
    let _ = writeln!(s, "\ndef {name}(x):");
    let _ = writeln!(
        s,
        "    if len(x) != {}:\n        raise ValueError(\"x must have {} entries\")",
        law.n, law.n
    );
    for i in 0..law.n {
        let _ = writeln!(s, "    x{i} = float(x[{i}])");
    }
    s.push_str(&code.locals);
    let _ = writeln!(s, "    h = {}", code.h);
    match code.eps {
        None => {
            let _ = writeln!(
                s,
                "    if h > 0.0:\n        return [{}]",
                code.up.join(", ")
            );
            let _ = writeln!(s, "    return [{}]", code.um.join(", "));
        }
        Some(eps) => {
            let _ = writeln!(s, "    sv = _div(h, {})", Python.literal(eps));
            s.push_str("    phi = 1.0 if sv >= 1.0 else (-1.0 if sv <= -1.0 else 0.5 * sv * (3.0 - sv * sv))\n");
            s.push_str("    wp, wm = 0.5 * (1.0 + phi), 0.5 * (1.0 - phi)\n");
            let terms: Vec<String> = code
                .up
                .iter()
                .zip(&code.um)
                .map(|(p, m)| format!("wp * {p} + wm * {m}"))
                .collect();
            let _ = writeln!(s, "    return [{}]", terms.join(", "));
        }
    }
    s
}

/// libm's hypot for Python: `math.hypot` has an algorithm of its own.
const PYTHON_HYPOT: &str = r#"

import ctypes
import ctypes.util

_libm = ctypes.CDLL(ctypes.util.find_library("m"))
_libm.hypot.restype = ctypes.c_double
_libm.hypot.argtypes = (ctypes.c_double, ctypes.c_double)


def _hypot(a, b):
    return _libm.hypot(a, b)
"#;

const PYTHON_HELPERS: &str = r#"

def _sin(a):
    return math.nan if math.isinf(a) else math.sin(a)


def _cos(a):
    return math.nan if math.isinf(a) else math.cos(a)


def _tan(a):
    return math.nan if math.isinf(a) else math.tan(a)


def _exp(a):
    try:
        return math.exp(a)
    except OverflowError:
        return math.inf


def _ln(a):
    if a != a or a < 0.0:
        return math.nan
    return -math.inf if a == 0.0 else math.log(a)


def _sqrt(a):
    return math.nan if (a != a or a < 0.0) else math.sqrt(a)


def _sinh(a):
    try:
        return math.sinh(a)
    except OverflowError:
        return math.copysign(math.inf, a)


def _cosh(a):
    try:
        return math.cosh(a)
    except OverflowError:
        return math.inf


def _sign(a):
    return 1.0 if a > 0.0 else (-1.0 if a < 0.0 else a * 0.0)


def _step(a):
    return 1.0 if a > 0.0 else (0.0 if a < 0.0 else (0.5 if a == 0.0 else a))


def _sat(a):
    return a if a != a else (-1.0 if a < -1.0 else (1.0 if a > 1.0 else a))


def _min(a, b):
    if a != a or b != b:
        return math.nan
    if a < b:
        return a
    if b < a:
        return b
    return a if math.copysign(1.0, a) < 0.0 else b


def _max(a, b):
    if a != a or b != b:
        return math.nan
    if a > b:
        return a
    if b > a:
        return b
    return b if math.copysign(1.0, a) < 0.0 else a


def _greater(a, b):
    return b if b > a else a


def _div(a, b):
    if b == 0.0:
        if a != a or a == 0.0:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def _pow(a, b):
    try:
        r = math.pow(a, b)
    except ValueError:
        if a == 0.0 and b < 0.0:
            # IEEE pow: ±0 to a negative power is ±inf (−inf only for −0 and an odd integer b).
            odd = float(b).is_integer() and int(b) % 2 == 1
            return -math.inf if (odd and math.copysign(1.0, a) < 0.0) else math.inf
        return math.nan
    except OverflowError:
        return math.inf if (a > 0.0 or float(b).is_integer() and int(b) % 2 == 0) else -math.inf
    return r


def _powi(a, k):
    if k == 2:
        return a * a
    if k == 3:
        return a * a * a
    e = -k if k < 0 else k
    r, b = 1.0, a
    while e:
        if e & 1:
            r *= b
        b *= b
        e >>= 1
    return _div(1.0, r) if k < 0 else r
"#;

fn rust_source(law: &Law, code: &Code) -> String {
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

/// The header line for a certificate: its verdict, the rate and what it covers.
pub fn certificate_note(c: &crate::core::verify::certify::Certificate) -> String {
    use crate::core::verify::certify::Verdict;
    match (&c.verdict, &c.counterexample) {
        (Verdict::Certified, _) => format!(
            "certificate: CERTIFIED on C_d at rate {} (interval branch-and-bound, {} boxes)",
            c.rate, c.certified
        ),
        (Verdict::Counterexample, Some(x)) => format!(
            "certificate: COUNTEREXAMPLE: condition {} fails at x = {:?}",
            x.condition, x.x
        ),
        (Verdict::Counterexample, None) => "certificate: COUNTEREXAMPLE".into(),
        (Verdict::Undecided, _) => format!(
            "certificate: UNDECIDED after {:.1} s ({:.0}% of C_d certified): no guarantee",
            c.elapsed_secs,
            100.0 * c.certified_fraction
        ),
    }
}

/// The header notes every exported controller carries: the certificate's verdict and the
/// date of generation.
pub fn dated_notes(verdict: String) -> Vec<String> {
    vec![verdict, format!("generated on {}", today_utc())]
}

/// Today's date (UTC) as YYYY-MM-DD, for the header.
pub fn today_utc() -> String {
    let secs = web_time::SystemTime::now()
        .duration_since(web_time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_language_names_itself_and_rejects_others() {
        for l in Lang::ALL {
            assert_eq!(l.as_str().parse::<Lang>().unwrap(), l);
        }
        assert!(matches!(
            "fortran".parse::<Lang>(),
            Err(CodegenError::Lang(_))
        ));
    }

    #[test]
    fn shared_subexpressions_are_one_local() {
        let mut sc = crate::core::model::reference::shipped("example1");
        sc.u_plus = Some(vec!["sin(x1*x2) + sin(x1*x2)^2".into()]);
        let code = controller(&sc, Lang::C, &ControllerOptions::default()).unwrap();
        assert_eq!(code.matches("= cl_sin(").count(), 1, "{code}");
    }

    #[test]
    fn parameters_are_named_constants_used_as_the_tool_folded_them() {
        let mut sc = crate::core::model::reference::shipped("example1");
        sc.params.insert("k".into(), 10.0);
        sc.u_plus = Some(vec!["-k*x2".into()]);
        let code = controller(&sc, Lang::Rust, &ControllerOptions::default()).unwrap();
        assert!(code.contains("pub const p_k: f64 = 10.0_f64;"), "{code}");
        // The graph folds −k into the constant −10: the code multiplies by it too.
        assert!(code.contains("= (-10.0_f64) * x[1];"), "{code}");
        // Where the graph keeps k's value as it is, the code names it.
        sc.u_plus = Some(vec!["k*x2".into()]);
        let code = controller(&sc, Lang::Rust, &ControllerOptions::default()).unwrap();
        assert!(code.contains("= p_k * x[1];"), "{code}");
    }

    #[test]
    fn the_date_is_a_civil_date() {
        let d = today_utc();
        assert_eq!(d.len(), 10);
        assert!(d.starts_with("20"));
    }
}
