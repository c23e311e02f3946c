//! Tokenizer and recursive-descent parser for the expression language.
//!
//! Grammar (lowest to highest precedence):
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := '-' unary | '+' unary | power
//! power   := primary ('^' unary)?            (right-associative; -x^2 = -(x^2))
//! primary := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
//! ```

use std::ops::Range;

/// A parse or name-resolution error, located by a byte span in the source text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message} (at {}..{})", span.start, span.end)]
pub struct ParseError {
    /// Byte range of the offending text in the source string.
    pub span: Range<usize>,
    /// A message written for a person.
    pub message: String,
}

impl ParseError {
    fn new(span: Range<usize>, message: impl Into<String>) -> Self {
        Self {
            span,
            message: message.into(),
        }
    }

    /// Renders the error with the source line and a caret under the span.
    pub fn render(&self, source: &str) -> String {
        let start = self.span.start.min(source.len());
        let end = self.span.end.clamp(start, source.len());
        let prefix = source[..start].chars().count();
        let width = source[start..end].chars().count().max(1);
        format!(
            "{}\n  {}\n  {}{}",
            self.message,
            source,
            " ".repeat(prefix),
            "^".repeat(width)
        )
    }
}

/// Functions the language knows, with their arity.
pub const FUNCTIONS: &[(&str, usize)] = &[
    ("sin", 1),
    ("cos", 1),
    ("tan", 1),
    ("exp", 1),
    ("ln", 1),
    ("log", 1),
    ("sqrt", 1),
    ("abs", 1),
    ("sign", 1),
    ("tanh", 1),
    ("sinh", 1),
    ("cosh", 1),
    ("atan", 1),
    ("sat", 1),
    ("atan2", 2),
    ("min", 2),
    ("max", 2),
];

/// Binary operators of the surface syntax.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinaryOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
    /// `a ^ b`
    Pow,
}

/// The abstract syntax tree, with spans kept for name-resolution errors.
#[derive(Debug, Clone, PartialEq)]
pub enum Ast {
    /// A numeric literal.
    Num(f64),
    /// A name: state, parameter or constant.
    Name(String, Range<usize>),
    /// Unary minus, with the span from the `-` to the operand's end.
    Neg(Box<Ast>, Range<usize>),
    /// A binary operation, with the span from the left operand's start to the right's end.
    Binary(BinaryOp, Box<Ast>, Box<Ast>, Range<usize>),
    /// A function call.
    Call(String, Vec<Ast>, Range<usize>),
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Op(char),
    LParen,
    RParen,
    Comma,
    End,
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num(v) => format!("number `{v}`"),
        Tok::Ident(s) => format!("name `{s}`"),
        Tok::Op(c) => format!("`{c}`"),
        Tok::LParen => "`(`".into(),
        Tok::RParen => "`)`".into(),
        Tok::Comma => "`,`".into(),
        Tok::End => "end of input".into(),
    }
}

fn tokenize(src: &str) -> Result<Vec<(Tok, Range<usize>)>, ParseError> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if c.is_ascii_digit() || (c == b'.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
                i += 1;
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
                    j += 1;
                }
                if j < bytes.len() && bytes[j].is_ascii_digit() {
                    i = j;
                    while i < bytes.len() && bytes[i].is_ascii_digit() {
                        i += 1;
                    }
                }
            }
            let text = &src[start..i];
            let v: f64 = text
                .parse()
                .map_err(|_| ParseError::new(start..i, format!("`{text}` is not a number")))?;
            if !v.is_finite() {
                return Err(ParseError::new(
                    start..i,
                    format!("`{text}` is too large for a number (it would be infinite)"),
                ));
            }
            out.push((Tok::Num(v), start..i));
            continue;
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            out.push((Tok::Ident(src[start..i].to_string()), start..i));
            continue;
        }
        let tok = match c {
            b'+' | b'-' | b'*' | b'/' | b'^' => Tok::Op(c as char),
            b'(' => Tok::LParen,
            b')' => Tok::RParen,
            b',' => Tok::Comma,
            _ => {
                let ch = src[i..].chars().next().unwrap_or('?');
                let w = ch.len_utf8();
                return Err(ParseError::new(
                    i..i + w,
                    format!("unexpected character `{ch}`"),
                ));
            }
        };
        i += 1;
        out.push((tok, start..i));
    }
    out.push((Tok::End, src.len()..src.len()));
    Ok(out)
}

struct Parser {
    toks: Vec<(Tok, Range<usize>)>,
    pos: usize,
    depth: usize,
}

const MAX_DEPTH: usize = 200;

impl Parser {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos].0
    }
    fn span(&self) -> Range<usize> {
        self.toks[self.pos].1.clone()
    }
    fn bump(&mut self) -> (Tok, Range<usize>) {
        let t = self.toks[self.pos].clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(ParseError::new(self.span(), "expression nested too deeply"));
        }
        Ok(())
    }

    fn expr(&mut self) -> Result<(Ast, Range<usize>), ParseError> {
        self.enter()?;
        let (mut lhs, mut span) = self.term()?;
        loop {
            let op = match self.peek() {
                Tok::Op('+') => BinaryOp::Add,
                Tok::Op('-') => BinaryOp::Sub,
                _ => break,
            };
            self.bump();
            let (rhs, r) = self.term()?;
            span = span.start..r.end;
            lhs = Ast::Binary(op, Box::new(lhs), Box::new(rhs), span.clone());
        }
        self.depth -= 1;
        Ok((lhs, span))
    }

    fn term(&mut self) -> Result<(Ast, Range<usize>), ParseError> {
        let (mut lhs, mut span) = self.unary()?;
        loop {
            let op = match self.peek() {
                Tok::Op('*') => BinaryOp::Mul,
                Tok::Op('/') => BinaryOp::Div,
                _ => break,
            };
            self.bump();
            let (rhs, r) = self.unary()?;
            span = span.start..r.end;
            lhs = Ast::Binary(op, Box::new(lhs), Box::new(rhs), span.clone());
        }
        Ok((lhs, span))
    }

    fn unary(&mut self) -> Result<(Ast, Range<usize>), ParseError> {
        self.enter()?;
        let r = match self.peek() {
            Tok::Op('-') => {
                let (_, minus) = self.bump();
                let (a, r) = self.unary()?;
                let span = minus.start..r.end;
                (Ast::Neg(Box::new(a), span.clone()), span)
            }
            Tok::Op('+') => {
                let (_, plus) = self.bump();
                let (a, r) = self.unary()?;
                (a, plus.start..r.end)
            }
            _ => self.power()?,
        };
        self.depth -= 1;
        Ok(r)
    }

    fn power(&mut self) -> Result<(Ast, Range<usize>), ParseError> {
        let (base, b) = self.primary()?;
        if matches!(self.peek(), Tok::Op('^')) {
            self.bump();
            let (exp, e) = self.unary()?;
            let span = b.start..e.end;
            return Ok((
                Ast::Binary(BinaryOp::Pow, Box::new(base), Box::new(exp), span.clone()),
                span,
            ));
        }
        Ok((base, b))
    }

    fn primary(&mut self) -> Result<(Ast, Range<usize>), ParseError> {
        let (tok, span) = self.bump();
        let mut whole = span.clone();
        let node = match tok {
            Tok::Num(v) => Ast::Num(v),
            Tok::Ident(name) => {
                if matches!(self.peek(), Tok::LParen) {
                    let (_, open) = self.bump();
                    let Some(&(_, arity)) = FUNCTIONS.iter().find(|(f, _)| *f == name) else {
                        let known: Vec<&str> = FUNCTIONS.iter().map(|(f, _)| *f).collect();
                        return Err(ParseError::new(
                            span,
                            format!(
                                "unknown function `{name}`; the functions are {}",
                                known.join(", ")
                            ),
                        ));
                    };
                    let mut args = Vec::new();
                    if !matches!(self.peek(), Tok::RParen) {
                        loop {
                            args.push(self.expr()?.0);
                            if matches!(self.peek(), Tok::Comma) {
                                self.bump();
                                continue;
                            }
                            break;
                        }
                    }
                    if !matches!(self.peek(), Tok::RParen) {
                        return Err(ParseError::new(
                            self.span(),
                            format!(
                                "expected `)` to close `(` at {}, found {}",
                                open.start,
                                describe(self.peek())
                            ),
                        ));
                    }
                    let (_, close) = self.bump();
                    whole = span.start..close.end;
                    if args.len() != arity {
                        return Err(ParseError::new(
                            span.start..close.end,
                            format!(
                                "`{name}` takes {arity} argument{}, got {}",
                                if arity == 1 { "" } else { "s" },
                                args.len()
                            ),
                        ));
                    }
                    Ast::Call(name, args, span.start..close.end)
                } else {
                    Ast::Name(name, span)
                }
            }
            Tok::LParen => {
                let (inner, _) = self.expr()?;
                if !matches!(self.peek(), Tok::RParen) {
                    return Err(ParseError::new(
                        self.span(),
                        format!(
                            "expected `)` to close `(` at {}, found {}",
                            span.start,
                            describe(self.peek())
                        ),
                    ));
                }
                let (_, close) = self.bump();
                whole = span.start..close.end;
                inner
            }
            Tok::End => {
                return Err(ParseError::new(
                    span,
                    "expected a value, found end of input",
                ));
            }
            other => {
                return Err(ParseError::new(
                    span,
                    format!("expected a value, found {}", describe(&other)),
                ));
            }
        };
        // Catch implicit multiplication such as `2x` or `x(1+x)` with a helpful message.
        match self.peek() {
            Tok::Num(_) | Tok::Ident(_) | Tok::LParen => Err(ParseError::new(
                self.span(),
                format!(
                    "unexpected {} after a value; write `*` for multiplication",
                    describe(self.peek())
                ),
            )),
            _ => Ok((node, whole)),
        }
    }
}

/// Parses one expression. Never panics; errors carry the byte span of the problem.
pub fn parse(src: &str) -> Result<Ast, ParseError> {
    if src.trim().is_empty() {
        return Err(ParseError::new(0..src.len(), "empty expression"));
    }
    let toks = tokenize(src)?;
    let mut p = Parser {
        toks,
        pos: 0,
        depth: 0,
    };
    let (ast, _) = p.expr()?;
    if !matches!(p.peek(), Tok::End) {
        let t = p.peek().clone();
        let msg = if t == Tok::RParen {
            "unmatched `)`".to_string()
        } else {
            format!("unexpected {} after the expression", describe(&t))
        };
        return Err(ParseError::new(p.span(), msg));
    }
    Ok(ast)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unary_minus_binds_looser_than_power() {
        let a = parse("-x^2").unwrap();
        assert!(
            matches!(a, Ast::Neg(ref inner, _) if matches!(**inner, Ast::Binary(BinaryOp::Pow, _, _, _)))
        );
    }

    #[test]
    fn power_is_right_associative() {
        let a = parse("2^3^2").unwrap();
        let Ast::Binary(BinaryOp::Pow, l, r, _) = a else {
            panic!()
        };
        assert_eq!(*l, Ast::Num(2.0));
        assert!(matches!(*r, Ast::Binary(BinaryOp::Pow, _, _, _)));
    }

    #[test]
    fn unclosed_paren_names_the_open_position() {
        let e = parse("sin((x1+2)").unwrap_err();
        assert!(e.message.contains("to close `(` at 3"), "{}", e.message);
    }

    #[test]
    fn scientific_notation() {
        assert_eq!(parse("1e-3").unwrap(), Ast::Num(1e-3));
        assert_eq!(parse("2.5E2").unwrap(), Ast::Num(250.0));
    }

    #[test]
    fn implicit_multiplication_is_rejected_with_a_hint() {
        let e = parse("2x").unwrap_err();
        assert!(e.message.contains("`*`"));
        assert_eq!(e.span, 1..2);
    }

    #[test]
    fn wrong_arity() {
        let e = parse("atan2(1)").unwrap_err();
        assert!(e.message.contains("takes 2 arguments"));
    }

    #[test]
    fn spans_cover_operators_and_parentheses() {
        let a = parse("x + (1/0)").unwrap();
        let Ast::Binary(BinaryOp::Add, _, r, span) = a else {
            panic!()
        };
        assert_eq!(span, 0..9);
        assert!(matches!(*r, Ast::Binary(BinaryOp::Div, _, _, ref s) if *s == (5..8)));
    }

    #[test]
    fn an_infinite_literal_is_an_error_at_its_span() {
        let e = parse("2*1e400").unwrap_err();
        assert_eq!(e.span, 2..7);
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let s = "(".repeat(5000) + "1" + &")".repeat(5000);
        assert!(parse(&s).is_err());
        let s = "-".repeat(5000) + "1";
        assert!(parse(&s).is_err());
    }
}
