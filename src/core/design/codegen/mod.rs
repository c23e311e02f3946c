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
//!
//! Where it lives:
//! - `mod.rs` — [`Lang`], the options, the errors, the header, [`controller`];
//! - `law` — the law lowered to steps from the system's graph and the measure's arithmetic;
//! - `emit` — what every language shares: the `Syntax` trait, the body, the libm calls;
//! - `c`, `python`, `rust` — one file per target: its syntax and the source around the body.

use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;

mod c;
mod emit;
mod law;
mod python;
mod rust;

use c::{C, c_source};
use emit::{Code, Syntax, body, operand, uses_hypot};
use law::Law;
use python::{Python, python_source};
use rust::{Rust, rust_source};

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

/// Names the generated code uses itself, keywords of the three languages, and the C and
/// Python library names the body calls: a function may not be called any of them.
pub(super) const RESERVED: &[&str] = &[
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
    free_name(name, &['t', 'x'])
}

/// An ASCII identifier that is no keyword or library name nor one the generated code uses
/// itself ([`RESERVED`], `p_*`, `cl_*`, and a letter of `numbered` followed by digits).
pub(super) fn free_name(name: &str, numbered: &[char]) -> bool {
    let mut chars = name.chars();
    let identifier = chars.next().is_some_and(|c| c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
    let generated = name.starts_with("p_")
        || name.starts_with("cl_")
        || numbered.iter().any(|&p| {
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
            sys.c_bar()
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
    let python = Python::new(&sys.scenario.states, &opts.name);
    let syn: &dyn Syntax = match lang {
        Lang::C => &C,
        Lang::Python => &python,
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
        Lang::Python => python_source(&python, &law, &code),
        Lang::Rust => rust_source(&law, &code),
    })
}

/// The header line for a certificate: its verdict, the rate and what it covers.
pub fn certificate_note(c: &crate::core::verify::certify::Certificate) -> String {
    use crate::core::verify::certify::Verdict;
    let over = match c.parameter_qualifier() {
        q if q.is_empty() => String::new(),
        q => format!(" {q}"),
    };
    match (&c.verdict, &c.counterexample) {
        (Verdict::Certified, _) => format!(
            "certificate: CERTIFIED on C_d{over} at rate {} (interval branch-and-bound, {} boxes)",
            c.rate, c.certified
        ),
        (Verdict::Counterexample, Some(x)) => {
            let at: Vec<String> = c
                .parameter_ranges
                .iter()
                .zip(&x.params)
                .map(|((k, _), v)| format!(", {k} = {v}"))
                .collect();
            format!(
                "certificate: COUNTEREXAMPLE: condition {} fails at x = {:?}{}",
                x.condition,
                x.x,
                at.concat()
            )
        }
        (Verdict::Counterexample, None) => "certificate: COUNTEREXAMPLE".into(),
        (Verdict::Undecided, _) => format!(
            "certificate: UNDECIDED after {:.1} s ({:.0}% of C_d{over} certified): no guarantee",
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
        let mut sc = crate::core::model::shipped::shipped("example1");
        sc.u_plus = Some(vec!["sin(x1*x2) + sin(x1*x2)^2".into()]);
        let code = controller(&sc, Lang::C, &ControllerOptions::default()).unwrap();
        assert_eq!(code.matches("= cl_sin(").count(), 1, "{code}");
    }

    #[test]
    fn parameters_are_named_constants_used_as_the_tool_folded_them() {
        let mut sc = crate::core::model::shipped::shipped("example1");
        sc.params.insert("k".into(), 10.0.into());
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
