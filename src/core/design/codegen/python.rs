//! The Python target: its syntax, the helpers that keep the tool's semantics (NaN instead
//! of exceptions, libm's hypot through ctypes) and the source around the body.

use std::fmt::Write as _;

use super::emit::{Code, Syntax, uses_hypot};
use super::law::Law;
use crate::core::expr::{Bin, Un};

/// The Python target, with the local name of each state: the scenario's own name where it
/// is a safe Python identifier (so `x1` reads `x1`, as in the scenario, not `x0`), else
/// `x_<k>` (k from 1).
pub(super) struct Python {
    states: Vec<String>,
}

impl Python {
    /// The locals for `states`, none of them the function's `name` nor a name the generated
    /// code or Python uses.
    pub(super) fn new(states: &[String], name: &str) -> Self {
        let mut taken: Vec<String> = vec![name.to_string()];
        for (i, st) in states.iter().enumerate() {
            let mut local = if safe_local(st) {
                st.clone()
            } else {
                format!("x_{}", i + 1)
            };
            while taken.contains(&local) || states[i + 1..].contains(&local) {
                local.push('_');
            }
            taken.push(local);
        }
        Self {
            states: taken.split_off(1),
        }
    }
}

/// A state name usable as a local as it is: a free name ([`super::free_name`]; the states'
/// own `x<k>` included, since the locals are no longer numbered), and not `ValueError`.
fn safe_local(name: &str) -> bool {
    super::free_name(name, &['t']) && name != "ValueError"
}

impl Syntax for Python {
    fn non_finite(&self) -> [&'static str; 3] {
        ["math.nan", "math.inf", "(-math.inf)"]
    }
    fn state(&self, i: usize) -> String {
        self.states[i].clone()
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

pub(super) fn python_source(py: &Python, law: &Law, code: &Code) -> String {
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
        let _ = writeln!(s, "{} = {}", py.param(k), py.literal(*v));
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
    for (i, local) in py.states.iter().enumerate() {
        let _ = writeln!(s, "    {local} = float(x[{i}])");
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
            let _ = writeln!(s, "    sv = _div(h, {})", py.literal(eps));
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
