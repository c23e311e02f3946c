//! Controller code: the switched law u(x) of a scenario as a self-contained function in C99
//! (`<math.h>` only), Python (`math` only) or Rust (std only). It evaluates H, takes u⁺ where
//! H > 0 and u⁻ elsewhere (or, with ε, the regularised blend of `sim::transition`), with
//! the scenario's parameters as named constants. The code is generated from one expression
//! graph: every shared subexpression is one local, in dependency order, and each operation
//! keeps the tool's semantics (sign(0) = 0, step(0) = ½, sat, min/max ignoring NaN, NaN
//! instead of exceptions in Python).

use std::fmt::Write as _;

use crate::core::expr::{Bin, Graph, Node, NodeId, Scope, Un};
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;
use crate::core::verify::measures::mu_branches;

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

/// The law as graph nodes: H, u⁺ and u⁻, in a graph whose variables are the states and then
/// the parameters (so the parameters stay named).
struct Law {
    graph: Graph,
    n: usize,
    m: usize,
    params: Vec<(String, f64)>,
    h: NodeId,
    u_plus: Vec<NodeId>,
    u_minus: Vec<NodeId>,
}

impl Law {
    /// The law of `sys` (the tool's own compilation of `sc`, which validated it and gives
    /// the norm and c̄).
    fn new(sc: &Scenario, sys: &System) -> Result<Self, CodegenError> {
        let (n, m) = (sys.n, sys.m);
        let params: Vec<(String, f64)> = sc.params.iter().map(|(k, v)| (k.clone(), *v)).collect();
        let scope = Scope {
            states: sc
                .states
                .iter()
                .cloned()
                .chain(params.iter().map(|(k, _)| k.clone()))
                .collect(),
            params: Vec::new(),
        };
        let mut graph = Graph::new();
        let mut parse =
            |graph: &mut Graph, field: &str, src: &str| -> Result<NodeId, CodegenError> {
                graph.parse(src, &scope).map_err(|e| {
                    CodegenError::Scenario(ScenarioError::Expr {
                        field: field.to_string(),
                        message: e.message.clone(),
                        source_text: src.to_string(),
                        caret: String::new(),
                        span: e.span,
                    })
                })
            };
        let inputs =
            |graph: &mut Graph,
             parse: &mut dyn FnMut(&mut Graph, &str, &str) -> Result<NodeId, CodegenError>,
             field: &str,
             v: &Option<Vec<String>>|
             -> Result<Vec<NodeId>, CodegenError> {
                match v {
                    Some(v) => v.iter().map(|s| parse(graph, field, s)).collect(),
                    None => Ok(vec![graph.constant(0.0); m]),
                }
            };
        let u_plus = inputs(&mut graph, &mut parse, "u_plus", &sc.u_plus)?;
        let u_minus = inputs(&mut graph, &mut parse, "u_minus", &sc.u_minus)?;
        let h = if sc.switching.trim() == "auto" {
            let f: Vec<NodeId> =
                sc.f.iter()
                    .map(|s| parse(&mut graph, "f", s))
                    .collect::<Result<_, _>>()?;
            let jac: Vec<NodeId> = (0..n * n)
                .map(|k| graph.diff(f[k / n], (k % n) as u32))
                .collect();
            let (branches, exact) = mu_branches(&mut graph, &sys.norm, &jac, n);
            if !exact {
                return Err(CodegenError::NoClosedForm(n));
            }
            let mut mu = branches[0];
            for &b in &branches[1..] {
                mu = graph.bin(Bin::Max, mu, b);
            }
            let c = graph.constant(sys.c_bar);
            graph.add(mu, c)
        } else {
            parse(&mut graph, "switching", &sc.switching)?
        };
        Ok(Self {
            graph,
            n,
            m,
            params,
            h,
            u_plus,
            u_minus,
        })
    }

    /// Every operation node the outputs need, in dependency order (ids grow with depth).
    fn schedule(&self) -> Vec<NodeId> {
        let mut need = vec![false; self.graph.len()];
        let mut stack: Vec<NodeId> = std::iter::once(self.h)
            .chain(self.u_plus.iter().copied())
            .chain(self.u_minus.iter().copied())
            .collect();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut need[id as usize], true) {
                continue;
            }
            match self.graph.node(id) {
                Node::Un(_, a) | Node::PowI(a, _) => stack.push(a),
                Node::Bin(_, a, b) => stack.extend([a, b]),
                Node::Const(_) | Node::Var(_) => {}
            }
        }
        (0..self.graph.len() as NodeId)
            .filter(|&id| {
                need[id as usize]
                    && matches!(
                        self.graph.node(id),
                        Node::Un(..) | Node::Bin(..) | Node::PowI(..)
                    )
            })
            .collect()
    }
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
        } else if v < 0.0 {
            format!("({})", self.number(float_literal(v)))
        } else {
            self.number(float_literal(v))
        }
    }
    fn state(&self, i: usize) -> String;
    fn param(&self, name: &str) -> String;
    fn un(&self, op: Un, a: &str) -> String;
    fn bin(&self, op: Bin, a: &str, b: &str) -> String;
    fn powi(&self, a: &str, k: i32) -> String;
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
    fn param(&self, name: &str) -> String {
        format!("p_{name}")
    }
    fn un(&self, op: Un, a: &str) -> String {
        let f = match op {
            Un::Neg => return format!("-{a}"),
            Un::Sin => "sin",
            Un::Cos => "cos",
            Un::Tan => "tan",
            Un::Exp => "exp",
            Un::Ln => "log",
            Un::Sqrt => "sqrt",
            Un::Abs => "fabs",
            Un::Sign => "cl_sign",
            Un::Tanh => "tanh",
            Un::Sinh => "sinh",
            Un::Cosh => "cosh",
            Un::Atan => "atan",
            Un::Sat => "cl_sat",
            Un::Step => "cl_step",
        };
        format!("{f}({a})")
    }
    fn bin(&self, op: Bin, a: &str, b: &str) -> String {
        match op {
            Bin::Add => format!("{a} + {b}"),
            Bin::Sub => format!("{a} - {b}"),
            Bin::Mul => format!("{a} * {b}"),
            Bin::Div => format!("{a} / {b}"),
            Bin::Pow => format!("pow({a}, {b})"),
            Bin::Atan2 => format!("atan2({a}, {b})"),
            Bin::Min => format!("cl_min({a}, {b})"),
            Bin::Max => format!("cl_max({a}, {b})"),
        }
    }
    fn powi(&self, a: &str, k: i32) -> String {
        format!("cl_powi({a}, {k})")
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
    fn param(&self, name: &str) -> String {
        format!("p_{name}")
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
    fn param(&self, name: &str) -> String {
        format!("p_{name}")
    }
    fn un(&self, op: Un, a: &str) -> String {
        match op {
            Un::Neg => format!("-{a}"),
            Un::Sign => format!("cl_sign({a})"),
            Un::Sat => format!("cl_sat({a})"),
            Un::Step => format!("cl_step({a})"),
            // f64's methods carry the expression language's names.
            _ => format!("{a}.{}()", op.name()),
        }
    }
    fn bin(&self, op: Bin, a: &str, b: &str) -> String {
        match op {
            Bin::Add => format!("{a} + {b}"),
            Bin::Sub => format!("{a} - {b}"),
            Bin::Mul => format!("{a} * {b}"),
            Bin::Div => format!("{a} / {b}"),
            Bin::Pow => format!("{a}.powf({b})"),
            Bin::Atan2 => format!("{a}.atan2({b})"),
            Bin::Min => format!("cl_min({a}, {b})"),
            Bin::Max => format!("cl_max({a}, {b})"),
        }
    }
    fn powi(&self, a: &str, k: i32) -> String {
        format!("cl_powi({a}, {k})")
    }
    fn local(&self, name: &str, value: &str) -> String {
        format!("    let {name}: f64 = {value};\n")
    }
}

/// How an operand is written: a placeholder for a state, a parameter or a constant (the
/// language fills them in, [`resolve`]), or the local of an operation.
fn operand(law: &Law, id: NodeId) -> String {
    match law.graph.node(id) {
        Node::Const(v) => format!("@c{}", v.to_bits()),
        Node::Var(i) if (i as usize) < law.n => format!("@x{i}"),
        Node::Var(i) => format!("@p{}", i as usize - law.n),
        _ => format!("t{id}"),
    }
}

/// The body: one local per operation node, named `tK`, in dependency order.
fn body(law: &Law, syn: &dyn Syntax) -> String {
    let mut out = String::new();
    for id in law.schedule() {
        let value = match law.graph.node(id) {
            Node::Un(op, a) => syn.un(op, &operand(law, a)),
            Node::Bin(op, a, b) => syn.bin(op, &operand(law, a), &operand(law, b)),
            Node::PowI(a, k) => syn.powi(&operand(law, a), k),
            _ => continue,
        };
        out.push_str(&syn.local(&format!("t{id}"), &value));
    }
    out
}

/// Replaces the placeholders of states, parameters and constants by the language's forms.
fn resolve(text: &str, law: &Law, syn: &dyn Syntax) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(k) = rest.find('@') {
        out.push_str(&rest[..k]);
        let tail = &rest[k + 1..];
        let kind = tail.as_bytes().first().copied();
        let digits: String = tail[1..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        let value: u64 = digits.parse().unwrap_or(0);
        match kind {
            Some(b'x') => out.push_str(&syn.state(value as usize)),
            Some(b'p') => out.push_str(&syn.param(&law.params[value as usize].0)),
            Some(b'c') => out.push_str(&syn.literal(f64::from_bits(value))),
            _ => out.push('@'),
        }
        rest = &tail[1 + digits.len()..];
    }
    out.push_str(rest);
    out
}

/// Names the generated code uses itself, keywords of the three languages, and the C and
/// Python library names the body calls: a function may not be called any of them.
const RESERVED: &[&str] = &[
    // C
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
    "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict",
    "return", "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union",
    "unsigned", "void", "volatile", "while", "main", "sin", "cos", "tan", "exp", "log", "sqrt",
    "fabs", "tanh", "sinh", "cosh", "atan", "atan2", "pow", "fmin", "fmax", "NAN", "INFINITY",
    // Python
    "and", "as", "assert", "async", "await", "class", "def", "del", "elif", "except", "finally",
    "from", "global", "import", "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise",
    "try", "with", "yield", "None", "True", "False", "abs", "min", "max", "len", "math", "print",
    "list", "range", "sum", "type", "object", // Rust
    "fn", "let", "mut", "pub", "use", "mod", "impl", "trait", "match", "loop", "move", "ref",
    "self", "Self", "super", "crate", "where", "dyn", "true", "false", "f64", "i32", "usize",
    "box", "priv", "macro", "virtual", "override", "final", "abstract", "become", "unsafe", "gen",
    // The generated code's own names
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
fn header(sc: &Scenario, sys_norm: &str, c_bar: f64, opts: &ControllerOptions) -> Vec<String> {
    let mut lines = vec![
        format!(
            "{} — switched controller generated by contraction-lab",
            sc.name
        ),
        format!(
            "norm: mu_{sys_norm}{}, c_bar = {c_bar}",
            match (&sc.measure.weights, &sc.measure.metric) {
                (Some(w), _) => format!(" weighted by W = diag({w:?})"),
                (_, Some(p)) => format!(" with metric P = {p:?}"),
                _ => String::new(),
            }
        ),
        format!(
            "H(x) = {}",
            if sc.switching.trim() == "auto" {
                format!("mu_{sys_norm}(df/dx) + c_bar (automatic)")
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
    lines.extend(opts.notes.iter().cloned());
    // One comment line each: expressions and names may hold line breaks.
    lines
        .into_iter()
        .map(|l| l.replace(['\n', '\r'], " "))
        .collect()
}

/// Generates the controller.
pub fn controller(
    sc: &Scenario,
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
    let sys = System::new(sc)?;
    let law = Law::new(sc, &sys)?;
    let head = header(sc, sys.norm.kind.as_str(), sys.c_bar, opts);
    let syn: &dyn Syntax = match lang {
        Lang::C => &C,
        Lang::Python => &Python,
        Lang::Rust => &Rust,
    };
    // Placeholders are resolved in the code only, never in the header's free text.
    let code = |t: &str| resolve(t, &law, syn);
    let locals = code(&body(&law, syn));
    let h = code(&operand(&law, law.h));
    let up: Vec<String> = law
        .u_plus
        .iter()
        .map(|&id| code(&operand(&law, id)))
        .collect();
    let um: Vec<String> = law
        .u_minus
        .iter()
        .map(|&id| code(&operand(&law, id)))
        .collect();
    let text = match lang {
        Lang::C => c_source(
            &law,
            &head,
            &opts.name,
            &locals,
            &h,
            &up,
            &um,
            opts.regularized_eps,
        ),
        Lang::Python => python_source(
            &law,
            &head,
            &opts.name,
            &locals,
            &h,
            &up,
            &um,
            opts.regularized_eps,
        ),
        Lang::Rust => rust_source(
            &law,
            &head,
            &opts.name,
            &locals,
            &h,
            &up,
            &um,
            opts.regularized_eps,
        ),
    };
    Ok(text)
}

#[allow(clippy::too_many_arguments)]
fn c_source(
    law: &Law,
    head: &[String],
    name: &str,
    locals: &str,
    h: &str,
    up: &[String],
    um: &[String],
    eps: Option<f64>,
) -> String {
    let mut s = String::from("/*\n");
    for l in head {
        let _ = writeln!(s, " * {}", l.replace("*/", "* /"));
    }
    let _ = writeln!(
        s,
        " *\n * Interface: void {name}(const double *x, double *u); x has {} entries, u gets {}.\n * C99, <math.h> only (link with -lm).\n */\n#include <math.h>\n",
        law.n, law.m
    );
    for (k, v) in &law.params {
        let _ = writeln!(s, "static const double {} = {};", C.param(k), C.literal(*v));
    }
    s.push_str(
        "\nstatic inline double cl_sign(double a) { return a > 0.0 ? 1.0 : (a < 0.0 ? -1.0 : a * 0.0); }\n\
         static inline double cl_step(double a) { return a > 0.0 ? 1.0 : (a < 0.0 ? 0.0 : (a == 0.0 ? 0.5 : a)); }\n\
         static inline double cl_sat(double a) { return a != a ? a : (a < -1.0 ? -1.0 : (a > 1.0 ? 1.0 : a)); }\n\
         static inline double cl_min(double a, double b) { return (a != a || b != b) ? NAN : (a < b ? a : b); }\n\
         static inline double cl_max(double a, double b) { return (a != a || b != b) ? NAN : (a > b ? a : b); }\n\
         static inline double cl_powi(double a, int k) {\n\
         \x20   if (k == 2) return a * a;\n\
         \x20   if (k == 3) return a * a * a;\n\
         \x20   unsigned int e = k < 0 ? -(unsigned int)k : (unsigned int)k;\n\
         \x20   double r = 1.0, b = a;\n\
         \x20   while (e) { if (e & 1u) r *= b; b *= b; e >>= 1; }\n\
         \x20   return k < 0 ? 1.0 / r : r;\n\
         }\n\n",
    );
    let _ = writeln!(s, "void {name}(const double *x, double *u) {{");
    // A law need not read x or every parameter; no warnings for those.
    s.push_str("    (void)x;\n");
    for (k, _) in &law.params {
        let _ = writeln!(s, "    (void){};", C.param(k));
    }
    s.push_str(locals);
    let _ = writeln!(s, "    const double h = {h};");
    match eps {
        None => {
            s.push_str("    if (h > 0.0) {\n");
            for (j, e) in up.iter().enumerate() {
                let _ = writeln!(s, "        u[{j}] = {e};");
            }
            s.push_str("    } else {\n");
            for (j, e) in um.iter().enumerate() {
                let _ = writeln!(s, "        u[{j}] = {e};");
            }
            s.push_str("    }\n");
        }
        Some(eps) => {
            let _ = writeln!(s, "    const double sv = h / {};", C.literal(eps));
            s.push_str("    const double phi = sv >= 1.0 ? 1.0 : (sv <= -1.0 ? -1.0 : 0.5 * sv * (3.0 - sv * sv));\n");
            s.push_str("    const double wp = 0.5 * (1.0 + phi), wm = 0.5 * (1.0 - phi);\n");
            for (j, (p, m)) in up.iter().zip(um).enumerate() {
                let _ = writeln!(s, "    u[{j}] = wp * {p} + wm * {m};");
            }
        }
    }
    s.push_str("}\n");
    s
}

#[allow(clippy::too_many_arguments)]
fn python_source(
    law: &Law,
    head: &[String],
    name: &str,
    locals: &str,
    h: &str,
    up: &[String],
    um: &[String],
    eps: Option<f64>,
) -> String {
    let mut s = String::new();
    for l in head {
        let _ = writeln!(s, "# {l}");
    }
    let _ = writeln!(
        s,
        "#\n# Interface: {name}(x) takes a sequence of {} numbers and returns a list of {}.\n# Python 3, the standard library's math only. Every operation returns NaN or inf where\n# the tool does (no exceptions), so the law agrees with it everywhere.\nimport math\n",
        law.n, law.m
    );
    for (k, v) in &law.params {
        let _ = writeln!(s, "{} = {}", Python.param(k), Python.literal(*v));
    }
    s.push_str(PYTHON_HELPERS);
    let _ = writeln!(s, "\ndef {name}(x):");
    let _ = writeln!(
        s,
        "    if len(x) != {}:\n        raise ValueError(\"x must have {} entries\")",
        law.n, law.n
    );
    for i in 0..law.n {
        let _ = writeln!(s, "    x{i} = float(x[{i}])");
    }
    s.push_str(locals);
    let _ = writeln!(s, "    h = {h}");
    match eps {
        None => {
            let _ = writeln!(s, "    if h > 0.0:\n        return [{}]", up.join(", "));
            let _ = writeln!(s, "    return [{}]", um.join(", "));
        }
        Some(eps) => {
            let _ = writeln!(s, "    sv = _div(h, {})", Python.literal(eps));
            s.push_str("    phi = 1.0 if sv >= 1.0 else (-1.0 if sv <= -1.0 else 0.5 * sv * (3.0 - sv * sv))\n");
            s.push_str("    wp, wm = 0.5 * (1.0 + phi), 0.5 * (1.0 - phi)\n");
            let terms: Vec<String> = up
                .iter()
                .zip(um)
                .map(|(p, m)| format!("wp * {p} + wm * {m}"))
                .collect();
            let _ = writeln!(s, "    return [{}]", terms.join(", "));
        }
    }
    s
}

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
    return a if a != a else min(max(a, -1.0), 1.0)


def _min(a, b):
    if a != a or b != b:
        return math.nan
    return a if a < b else b


def _max(a, b):
    if a != a or b != b:
        return math.nan
    return a if a > b else b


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

#[allow(clippy::too_many_arguments)]
fn rust_source(
    law: &Law,
    head: &[String],
    name: &str,
    locals: &str,
    h: &str,
    up: &[String],
    um: &[String],
    eps: Option<f64>,
) -> String {
    let mut s = String::new();
    for l in head {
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
         fn cl_min(a: f64, b: f64) -> f64 { if a.is_nan() || b.is_nan() { f64::NAN } else { a.min(b) } }\n\
         fn cl_max(a: f64, b: f64) -> f64 { if a.is_nan() || b.is_nan() { f64::NAN } else { a.max(b) } }\n\n",
    );
    let _ = writeln!(
        s,
        "#[allow(unused_parens, non_snake_case, clippy::all)]\npub fn {name}(x: &[f64; {}]) -> [f64; {}] {{",
        law.n, law.m
    );
    // Every helper and x are "used" even by a law that needs none of them.
    s.push_str("    let _ = (x, cl_sign as fn(f64) -> f64, cl_step as fn(f64) -> f64, cl_sat as fn(f64) -> f64, cl_powi as fn(f64, i32) -> f64, cl_min as fn(f64, f64) -> f64, cl_max as fn(f64, f64) -> f64);\n");
    s.push_str(locals);
    let _ = writeln!(s, "    let h: f64 = {h};");
    match eps {
        None => {
            let _ = writeln!(
                s,
                "    if h > 0.0 {{ [{}] }} else {{ [{}] }}",
                up.join(", "),
                um.join(", ")
            );
        }
        Some(eps) => {
            let _ = writeln!(s, "    let sv = h / {};", Rust.literal(eps));
            s.push_str("    let phi = if sv >= 1.0 { 1.0 } else if sv <= -1.0 { -1.0 } else { 0.5 * sv * (3.0 - sv * sv) };\n");
            s.push_str("    let (wp, wm) = (0.5 * (1.0 + phi), 0.5 * (1.0 - phi));\n");
            let terms: Vec<String> = up
                .iter()
                .zip(um)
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
        assert_eq!(code.matches("= sin(").count(), 1, "{code}");
    }

    #[test]
    fn parameters_stay_named_constants() {
        let mut sc = crate::core::model::reference::shipped("example1");
        sc.params.insert("k".into(), 10.0);
        sc.u_plus = Some(vec!["-k*x2".into()]);
        let code = controller(&sc, Lang::Rust, &ControllerOptions::default()).unwrap();
        assert!(code.contains("pub const p_k: f64 = 10.0_f64;"), "{code}");
        assert!(
            code.contains("p_k *") || code.contains("* p_k") || code.contains("-p_k"),
            "{code}"
        );
    }

    #[test]
    fn the_date_is_a_civil_date() {
        let d = today_utc();
        assert_eq!(d.len(), 10);
        assert!(d.starts_with("20"));
    }
}
