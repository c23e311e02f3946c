//! Expressions typeset from their parsed tree: names with their digits as subscripts (x₁),
//! powers as superscripts (x²), Greek names as letters (α), `−` and `·` for minus and
//! times, a number juxtaposed with what it multiplies (3x₂), `|a|` and `√a`, and parentheses
//! only where precedence needs them. The result is a list of [`Run`]s (text and
//! [`Script`]); [`Typeset::text`] writes scripts as Unicode sub- and superscripts where every
//! character has one, and [`Typeset::layout_job`] draws the others small, raised or lowered.

use crate::core::expr::{Ast, BinaryOp, ParseError, parse};

/// Where a run sits on the line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Script {
    /// On the baseline.
    Normal,
    /// Lowered (x₁).
    Sub,
    /// Raised (x²).
    Sup,
}

/// A piece of text in one script.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Run {
    /// The characters, as typed (not yet Unicode scripts).
    pub text: String,
    /// Where it sits.
    pub script: Script,
}

/// A typeset expression: its runs, neighbours of one script merged.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Typeset {
    /// The runs in order.
    pub runs: Vec<Run>,
}

const GREEK: &[(&str, &str)] = &[
    ("alpha", "α"),
    ("beta", "β"),
    ("gamma", "γ"),
    ("delta", "δ"),
    ("epsilon", "ε"),
    ("eps", "ε"),
    ("zeta", "ζ"),
    ("eta", "η"),
    ("theta", "θ"),
    ("kappa", "κ"),
    ("lambda", "λ"),
    ("mu", "μ"),
    ("nu", "ν"),
    ("xi", "ξ"),
    ("pi", "π"),
    ("rho", "ρ"),
    ("sigma", "σ"),
    ("tau", "τ"),
    ("phi", "φ"),
    ("chi", "χ"),
    ("psi", "ψ"),
    ("omega", "ω"),
    ("Gamma", "Γ"),
    ("Delta", "Δ"),
    ("Theta", "Θ"),
    ("Lambda", "Λ"),
    ("Sigma", "Σ"),
    ("Phi", "Φ"),
    ("Psi", "Ψ"),
    ("Omega", "Ω"),
];

/// The Unicode superscript of a character, if it has one the fonts draw.
fn superscript(c: char) -> Option<char> {
    Some(match c {
        '0' => '⁰',
        '1' => '¹',
        '2' => '²',
        '3' => '³',
        '4' => '⁴',
        '5' => '⁵',
        '6' => '⁶',
        '7' => '⁷',
        '8' => '⁸',
        '9' => '⁹',
        '+' => '⁺',
        '-' | '−' => '⁻',
        '=' => '⁼',
        '(' => '⁽',
        ')' => '⁾',
        'n' => 'ⁿ',
        'i' => 'ⁱ',
        _ => return None,
    })
}

/// The Unicode subscript of a character, if it has one the fonts draw.
fn subscript(c: char) -> Option<char> {
    Some(match c {
        '0'..='9' => char::from_u32('₀' as u32 + (c as u32 - '0' as u32))?,
        '+' => '₊',
        '-' | '−' => '₋',
        '=' => '₌',
        '(' => '₍',
        ')' => '₎',
        _ => return None,
    })
}

/// A run's text in Unicode scripts, when every character has its script form.
fn scripted(text: &str, script: Script) -> Option<String> {
    let map = match script {
        Script::Normal => return Some(text.to_string()),
        Script::Sub => subscript,
        Script::Sup => superscript,
    };
    text.chars().map(map).collect()
}

impl Typeset {
    fn push(&mut self, text: &str, script: Script) {
        if text.is_empty() {
            return;
        }
        match self.runs.last_mut() {
            Some(last) if last.script == script => last.text.push_str(text),
            _ => self.runs.push(Run {
                text: text.to_string(),
                script,
            }),
        }
    }

    fn append(&mut self, other: Typeset) {
        for r in other.runs {
            self.push(&r.text, r.script);
        }
    }

    /// The same runs raised (a whole exponent); scripts inside a script stay in it.
    fn raised(self) -> Typeset {
        let mut t = Typeset::default();
        for r in self.runs {
            t.push(&r.text, Script::Sup);
        }
        t
    }

    /// Appends plain text on the baseline.
    pub fn then(mut self, text: &str) -> Self {
        self.push(text, Script::Normal);
        self
    }

    /// Appends another typeset piece.
    pub fn and(mut self, other: Typeset) -> Self {
        self.append(other);
        self
    }

    /// The text as drawn: scripts in Unicode where every character has a script form,
    /// else `_(…)` and `^(…)`.
    pub fn text(&self) -> String {
        let mut out = String::new();
        for r in &self.runs {
            match (scripted(&r.text, r.script), r.script) {
                (Some(s), _) => out.push_str(&s),
                (None, Script::Sub) => out.push_str(&format!("_({})", r.text)),
                (None, _) => out.push_str(&format!("^({})", r.text)),
            }
        }
        out
    }

    /// The runs as an egui layout: Unicode scripts where they exist, else the run in a
    /// smaller font, raised or lowered.
    pub fn layout_job(&self, size: f32, color: egui::Color32) -> egui::text::LayoutJob {
        let mut job = egui::text::LayoutJob::default();
        let normal = egui::TextFormat {
            font_id: egui::FontId::proportional(size),
            color,
            ..Default::default()
        };
        for r in &self.runs {
            match scripted(&r.text, r.script) {
                Some(s) => job.append(&s, 0.0, normal.clone()),
                None => {
                    let format = egui::TextFormat {
                        font_id: egui::FontId::proportional(0.7 * size),
                        valign: if r.script == Script::Sup {
                            egui::Align::TOP
                        } else {
                            egui::Align::BOTTOM
                        },
                        ..normal.clone()
                    };
                    job.append(&r.text, 0.0, format);
                }
            }
        }
        job
    }
}

/// A name typeset: a Greek name as its letter, trailing digits or what follows `_` as a
/// subscript (`x1` → x₁, `theta_2` → θ₂, `x_a` → x with a lowered a).
pub fn name(s: &str) -> Typeset {
    let (base, sub) = match s.split_once('_') {
        Some((b, rest)) if !b.is_empty() && !rest.is_empty() => (b, rest),
        _ => {
            let cut = s.trim_end_matches(|c: char| c.is_ascii_digit()).len();
            if cut == 0 { (s, "") } else { s.split_at(cut) }
        }
    };
    let base = GREEK
        .iter()
        .find(|(g, _)| *g == base)
        .map_or(base, |(_, l)| l);
    let mut t = Typeset::default();
    t.push(base, Script::Normal);
    t.push(sub, Script::Sub);
    t
}

/// A number as typeset: integers plain, very small or large ones as m·10ᵏ.
fn number(v: f64) -> Typeset {
    let mut t = Typeset::default();
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e7).contains(&a) {
        let s = format!("{v:e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        if m != "1" {
            t.push(m, Script::Normal);
            t.push("·", Script::Normal);
        }
        t.push("10", Script::Normal);
        t.push(e, Script::Sup);
    } else {
        t.push(&format!("{v}"), Script::Normal);
    }
    t
}

/// Binding strength: sums 1, products 2, a sign 3, powers 4, atoms 5.
fn precedence(a: &Ast) -> u8 {
    match a {
        Ast::Binary(BinaryOp::Add | BinaryOp::Sub, ..) => 1,
        Ast::Binary(BinaryOp::Mul | BinaryOp::Div, ..) => 2,
        Ast::Neg(..) => 3,
        Ast::Num(v) if *v < 0.0 => 3,
        Ast::Binary(BinaryOp::Pow, ..) => 4,
        _ => 5,
    }
}

fn wrapped(a: &Ast, parens: bool) -> Typeset {
    let inner = tree(a);
    if parens {
        Typeset::default().then("(").and(inner).then(")")
    } else {
        inner
    }
}

/// Whether a factor is short enough to be written against what it multiplies: a number,
/// a one-letter name, or a product ending in one.
fn short(a: &Ast) -> bool {
    match a {
        Ast::Num(v) => *v >= 0.0,
        Ast::Name(n, _) => name(n)
            .runs
            .first()
            .is_some_and(|r| r.text.chars().count() == 1),
        Ast::Neg(x, _) => short(x),
        Ast::Binary(BinaryOp::Mul, _, r, _) => short(r),
        _ => false,
    }
}

/// Whether `a · b` can be written `ab`: a short factor before a name, a call or a power of
/// a name.
fn juxtaposes(a: &Ast, b: &Ast) -> bool {
    let starts_with_letter = match b {
        Ast::Name(..) | Ast::Call(..) => true,
        Ast::Binary(BinaryOp::Pow, base, ..) => matches!(**base, Ast::Name(..)),
        _ => false,
    };
    short(a) && starts_with_letter
}

/// The tree typeset.
pub fn tree(a: &Ast) -> Typeset {
    match a {
        Ast::Num(v) => number(*v),
        Ast::Name(n, _) => name(n),
        Ast::Neg(x, _) => Typeset::default()
            .then("−")
            .and(wrapped(x, precedence(x) <= 2)),
        Ast::Binary(op, l, r, _) => {
            let (pl, pr) = (precedence(l), precedence(r));
            match op {
                BinaryOp::Add | BinaryOp::Sub => {
                    let sign = if *op == BinaryOp::Add { " + " } else { " − " };
                    // a + (−b) reads a − b only when written so; keep what was typed.
                    let right_parens = pr == 1 && *op == BinaryOp::Sub || pr == 3;
                    wrapped(l, false).then(sign).and(wrapped(r, right_parens))
                }
                BinaryOp::Mul => {
                    let left = wrapped(l, pl < 2);
                    let right = wrapped(r, pr <= 3);
                    let sep = if juxtaposes(l, r) || pr <= 3 && pl >= 2 {
                        ""
                    } else {
                        "·"
                    };
                    left.then(sep).and(right)
                }
                BinaryOp::Div => wrapped(l, pl < 2).then("/").and(wrapped(r, pr <= 3)),
                BinaryOp::Pow => {
                    let base = wrapped(l, pl <= 4);
                    base.and(tree(r).raised())
                }
            }
        }
        Ast::Call(f, args, _) => {
            let arg = |k: usize| args.get(k).map(tree).unwrap_or_default();
            match f.as_str() {
                "abs" => Typeset::default().then("|").and(arg(0)).then("|"),
                "sqrt" => match args.first() {
                    Some(x) if precedence(x) == 5 => Typeset::default().then("√").and(arg(0)),
                    _ => Typeset::default().then("√(").and(arg(0)).then(")"),
                },
                _ => {
                    let mut t = Typeset::default().then(f).then("(");
                    for k in 0..args.len() {
                        if k > 0 {
                            t = t.then(", ");
                        }
                        t = t.and(arg(k));
                    }
                    t.then(")")
                }
            }
        }
    }
}

/// An expression's source typeset (its parse error if it does not parse).
pub fn expression(src: &str) -> Result<Typeset, ParseError> {
    parse(src).map(|a| tree(&a))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(src: &str) -> String {
        expression(src).unwrap().text()
    }

    fn run(text: &str, script: Script) -> Run {
        Run {
            text: text.into(),
            script,
        }
    }

    #[test]
    fn powers_subscripts_and_a_fraction_have_their_runs() {
        let t = expression("x1^2 + 3*x2/x1").unwrap();
        assert_eq!(
            t.runs,
            vec![
                run("x", Script::Normal),
                run("1", Script::Sub),
                run("2", Script::Sup),
                run(" + 3x", Script::Normal),
                run("2", Script::Sub),
                run("/x", Script::Normal),
                run("1", Script::Sub),
            ]
        );
        assert_eq!(t.text(), "x₁² + 3x₂/x₁");
    }

    #[test]
    fn parentheses_only_where_precedence_needs_them() {
        assert_eq!(text("-4*x1"), "−4x₁");
        assert_eq!(text("x2^2 - 6*x2"), "x₂² − 6x₂");
        assert_eq!(text("(x1 + x2)^2"), "(x₁ + x₂)²");
        assert_eq!(text("x1 - (x2 - 1)"), "x₁ − (x₂ − 1)");
        assert_eq!(text("x1 - x2 + 1"), "x₁ − x₂ + 1");
        assert_eq!(text("a/(b*c)"), "a/(bc)");
        assert_eq!(text("(a+b)/c"), "(a + b)/c");
        assert_eq!(text("-x^2"), "−x²");
        assert_eq!(text("(-x)^2"), "(−x)²");
        assert_eq!(text("x*(-y)"), "x(−y)");
        assert_eq!(text("2*(x+1)"), "2(x + 1)");
        assert_eq!(text("x1*x2"), "x₁x₂");
        assert_eq!(text("gain*x"), "gain·x");
        assert_eq!(text("x*3"), "x·3");
    }

    #[test]
    fn names_calls_and_numbers() {
        assert_eq!(text("theta_2 + alpha*omega"), "θ₂ + αω");
        assert_eq!(
            text("sin(x1) + abs(x2) + sqrt(x3) + sqrt(x+1)"),
            "sin(x₁) + |x₂| + √x₃ + √(x + 1)"
        );
        assert_eq!(text("min(x, 2*y)"), "min(x, 2y)");
        assert_eq!(text("pi*x"), "πx");
        assert_eq!(text("1e-12*x"), "10⁻¹²x");
        assert_eq!(text("2.5e8"), "2.5·10⁸");
        assert_eq!(text("0.25*x"), "0.25x");
        assert_eq!(text("x^n"), "xⁿ");
    }

    #[test]
    fn scripts_without_unicode_forms_are_drawn_small() {
        let t = expression("x^(a+1)").unwrap();
        assert_eq!(
            t.runs,
            vec![run("x", Script::Normal), run("a + 1", Script::Sup)]
        );
        assert_eq!(t.text(), "x^(a + 1)");
        let job = t.layout_job(14.0, egui::Color32::WHITE);
        assert_eq!(job.text, "xa + 1");
        assert_eq!(job.sections.len(), 2);
        assert!(job.sections[1].format.font_id.size < 14.0);
        assert_eq!(job.sections[1].format.valign, egui::Align::TOP);
        // Digits become Unicode scripts at the normal size.
        let job = expression("x1^2")
            .unwrap()
            .layout_job(14.0, egui::Color32::WHITE);
        assert_eq!(job.text, "x₁²");
        assert!(job.sections.iter().all(|s| s.format.font_id.size == 14.0));
        assert_eq!(
            name("x_a").runs,
            vec![run("x", Script::Normal), run("a", Script::Sub)]
        );
    }
}
