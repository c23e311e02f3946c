//! The law as the tool evaluates it, lowered to steps: u⁺, u⁻ and H from the system's own
//! graph, then the automatic H's measure arithmetic as `Norm::mu` does it (`Law`, `Tape`).

use super::CodegenError;
use crate::core::expr::{Bin, Graph, Node, NodeId, Un, eval_bin};
use crate::core::model::measure::{Norm, NormKind};
use crate::core::model::system::System;

/// An operand of the generated code.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Arg {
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
pub(super) enum Step {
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
pub(super) struct Tape {
    pub(super) steps: Vec<Step>,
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
pub(super) struct Law {
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) params: Vec<(String, f64)>,
    pub(super) tape: Tape,
    pub(super) h: Arg,
    pub(super) u_plus: Vec<Arg>,
    pub(super) u_minus: Vec<Arg>,
}

impl Law {
    pub(super) fn new(sys: &System) -> Result<Self, CodegenError> {
        let (n, m) = (sys.n, sys.m);
        let params: Vec<(String, f64)> = sys
            .scenario
            .params
            .iter()
            .map(|(k, v)| (k.clone(), v.value))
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
            tape.bin(Bin::Add, mu, Arg::C(sys.c_bar()))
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
