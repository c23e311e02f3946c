//! Synthesis of u⁺ = Σ_k θ_k φ_k by linear programming (the paper's closing line: "a convex
//! optimization problem to compute numerically ... control gains").
//!
//! With F⁺ = f + g u⁺, the Jacobian ∂F⁺/∂x = ∂f/∂x + Σ_jk θ_jk ∂(g_{:,j} φ_k)/∂x is affine in
//! θ. For μ1 and μ∞ with a fixed weight W, μ(A) = max over columns (rows) of
//! `a_cc + Σ_{r≠c} |a_rc|` of W A W⁻¹, so μ(∂F⁺/∂x) ≤ −c̄ at a point is a set of linear
//! inequalities with one auxiliary variable per θ-dependent off-diagonal entry
//! (t ≥ ±a_rc). Condition 3 at a point of Σ, μ(g (u⁺ − u⁻) ∇Hᵀ) = 0, is μ(M(θ)) ≤ 0 for
//! n ≥ 2 (a rank-one matrix has μ ≥ 0 since μ ≥ max Re λ and one eigenvalue is 0) and the
//! equality M(θ) = 0 for n = 1. The objective is the control effort: the largest |u⁺| over
//! the sampled S̄⁺ ∩ C_d, or Σ|θ|.
//!
//! The LP is solved on a coarse grid of S̄⁺ ∩ C_d plus the Σ points on its edges, the law is
//! checked on a finer grid, violated points are added, and the LP is solved again; once the
//! grid holds, the interval certificate ([`crate::core::verify::certify`]) may add a proved
//! counterexample the same way. Condition 2 does not depend on u⁺: it is reported, not
//! designed. In the 2-norm condition 1 is a matrix inequality: a second-order cone for
//! n = 2, an LMI for n ≥ 3 ([`super::lmi`]); condition 3's rank-one jump is linear.

use std::collections::HashSet;

use good_lp::{Expression, ProblemVariables, Solution, SolverModel, Variable, variable};

use crate::core::analysis::{self, ConditionsReport, sample_regions};
use crate::core::design::cone::{AffineRow, ConeProgram, combine, scale};
use crate::core::design::effort::{PeakEffort, peak_effort};
use crate::core::design::lmi::{self, LmiFailure, LmiOptions, SymAffine};
use crate::core::expr::{Graph, NodeId, Program, Scratch};
use crate::core::model::measure::NormKind;
use crate::core::model::scenario::{Scenario, ScenarioError};
use crate::core::model::system::System;
use crate::core::verify::certify::{self, Certificate, CertifyOptions};

/// The functions u⁺ is a combination of.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Basis {
    /// All monomials of the sampled states up to this total degree, the constant included.
    Monomials(u32),
    /// Typed functions φ_k of the states.
    Functions(Vec<String>),
}

impl std::str::FromStr for Basis {
    type Err = String;

    /// `monomials:D` (or `poly:D`) or a comma-separated list of expressions (commas inside
    /// parentheses belong to the expression).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        for prefix in ["monomials", "poly"] {
            if let Some(rest) = t.strip_prefix(prefix) {
                let rest = rest.trim();
                if rest.is_empty() {
                    return Ok(Self::Monomials(1));
                }
                if let Some(d) = rest.strip_prefix(':') {
                    return match d.trim().parse::<u32>() {
                        Ok(d) if d <= 8 => Ok(Self::Monomials(d)),
                        Ok(d) => Err(format!("monomial degree {d} is too high (at most 8)")),
                        Err(_) => Err(format!("`{}` is not a degree", d.trim())),
                    };
                }
            }
        }
        let mut terms = Vec::new();
        let mut depth = 0i32;
        let mut cur = String::new();
        for ch in t.chars() {
            match ch {
                '(' => depth += 1,
                ')' => depth -= 1,
                _ => {}
            }
            if (ch == ',' || ch == ';') && depth == 0 {
                terms.push(std::mem::take(&mut cur));
            } else {
                cur.push(ch);
            }
        }
        terms.push(cur);
        let terms: Vec<String> = terms.into_iter().map(|s| s.trim().to_string()).collect();
        if terms.iter().any(String::is_empty) {
            return Err(
                "the basis has an empty term (two commas in a row, or a trailing comma)".into(),
            );
        }
        Ok(Self::Functions(terms))
    }
}

impl Basis {
    /// The basis functions as expression text.
    pub fn terms(&self, states: &[String], sampled: &[usize]) -> Vec<String> {
        match self {
            Self::Functions(v) => v.clone(),
            Self::Monomials(d) => {
                let mut out = Vec::new();
                let k = sampled.len();
                let mut exps = vec![0u32; k];
                for total in 0..=*d {
                    monomials_of_degree(total, 0, &mut exps, &mut |e| {
                        let parts: Vec<String> = e
                            .iter()
                            .enumerate()
                            .filter(|(_, p)| **p > 0)
                            .map(|(i, &p)| {
                                let name = &states[sampled[i]];
                                if p == 1 {
                                    name.clone()
                                } else {
                                    format!("{name}^{p}")
                                }
                            })
                            .collect();
                        out.push(if parts.is_empty() {
                            "1".to_string()
                        } else {
                            parts.join("*")
                        });
                    });
                }
                out
            }
        }
    }
}

impl std::fmt::Display for Basis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Monomials(d) => write!(f, "monomials:{d}"),
            Self::Functions(v) => write!(f, "{}", v.join(", ")),
        }
    }
}

fn monomials_of_degree(left: u32, i: usize, exps: &mut Vec<u32>, emit: &mut dyn FnMut(&[u32])) {
    if i + 1 >= exps.len() {
        if let Some(last) = exps.len().checked_sub(1) {
            exps[last] = left;
            emit(exps);
            exps[last] = 0;
        } else if left == 0 {
            emit(exps);
        }
        return;
    }
    for p in (0..=left).rev() {
        exps[i] = p;
        monomials_of_degree(left - p, i + 1, exps, emit);
    }
    exps[i] = 0;
}

/// What the synthesis minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    /// The largest |u⁺_j(x)| over the sampled S̄⁺ ∩ C_d.
    MaxAbs,
    /// Σ |θ|.
    SumAbs,
}

impl std::str::FromStr for Objective {
    type Err = String;

    /// "max-abs" (also "max", "peak") or "sum-abs" (also "l1", "sum").
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "max-abs" | "max" | "peak" => Ok(Self::MaxAbs),
            "sum-abs" | "l1" | "sum" => Ok(Self::SumAbs),
            other => Err(format!("`{other}`: use max-abs or sum-abs")),
        }
    }
}

impl Objective {
    /// "max-abs" or "sum-abs".
    pub fn as_str(self) -> &'static str {
        match self {
            Self::MaxAbs => "max-abs",
            Self::SumAbs => "sum-abs",
        }
    }
}

/// Settings of a synthesis run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SynthesisOptions {
    /// The basis of u⁺.
    pub basis: Basis,
    /// The effort to minimise.
    pub objective: Objective,
    /// Points per sampled axis of the first LP.
    pub grid: usize,
    /// Points per sampled axis of the check after each solve.
    pub verify_grid: usize,
    /// Solve–check–add rounds at most.
    pub max_rounds: usize,
    /// |θ| ≤ this (keeps the LP bounded).
    pub coefficient_bound: f64,
    /// Design for μ(∂F⁺/∂x) ≤ −c̄ − margin on the LP's points (≥ 0; a margin makes the law
    /// hold between grid points too, at the price of effort).
    pub margin: f64,
    /// Run the interval certificate on the result (and refine on its counterexample).
    pub certify: Option<CertifyOptions>,
}

impl Default for SynthesisOptions {
    fn default() -> Self {
        Self {
            basis: Basis::Monomials(2),
            objective: Objective::MaxAbs,
            grid: 21,
            verify_grid: 201,
            max_rounds: 8,
            coefficient_bound: 1e6,
            margin: 0.0,
            certify: Some(refinement_certificate()),
        }
    }
}

/// Boxes the certificate of each candidate law may evaluate (about 4 s natively).
pub const REFINEMENT_BOXES: usize = 60_000;

/// The certificate a synthesis refines on: its budget is in boxes, not seconds, so that every
/// platform gets the same law (the browser's wasm is slower, and a certificate cut short
/// there finds no counterexample to refine on); the clock is only a guard.
pub fn refinement_certificate() -> CertifyOptions {
    CertifyOptions {
        max_boxes: REFINEMENT_BOXES,
        time_limit_secs: 120.0,
        ..Default::default()
    }
}

/// The most coefficients θ a synthesis takes (keeps the LP interactive).
pub const MAX_COEFFICIENTS: usize = 120;

/// Why no law came out.
#[derive(Debug, thiserror::Error)]
pub enum SynthesisError {
    /// The scenario does not compile.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A basis term does not parse.
    #[error("basis term `{term}`: {message}")]
    Basis {
        /// The term.
        term: String,
        /// The parse error.
        message: String,
    },
    /// Too many coefficients for an interactive LP.
    #[error(
        "the basis gives {0} coefficients (inputs × functions); at most {MAX_COEFFICIENTS} — use a lower degree or fewer functions"
    )]
    TooLarge(usize),
    /// No system input can act (g = 0 or no inputs).
    #[error("the system has no inputs (m = 0): there is no u⁺ to design")]
    NoInputs,
    /// The LP has no solution.
    #[error(
        "no u⁺ in the span of {basis} with {limits} satisfies conditions 1 and 3 on the grid (the LP is infeasible): {reason}{hint}"
    )]
    Infeasible {
        /// The basis tried.
        basis: String,
        /// What the program was bounded by: the coefficients' bound and condition 1's margin.
        limits: String,
        /// The constraint that cannot be met.
        reason: String,
        /// A suggestion.
        hint: String,
    },
    /// A negative or non-finite margin.
    #[error("the margin must be finite and ≥ 0, got {0}")]
    Margin(f64),
    /// The solver failed otherwise.
    #[error("the LP solver failed: {0}")]
    Solver(String),
}

/// The law found, with its checks (read back, e.g. from a web worker, without its
/// certificate: the playground certifies a law itself).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Synthesis {
    /// The law holds: the check grid says so and, when a certificate was asked for, it is
    /// certified on C_d.
    pub holds: bool,
    /// u⁺, one expression per input.
    pub u_plus: Vec<String>,
    /// The basis functions.
    pub basis: Vec<String>,
    /// `θ[j][k]`: coefficient of φ_k in input j.
    pub theta: Vec<Vec<f64>>,
    /// The objective minimised.
    pub objective: Objective,
    /// The effort of the law: for max-abs the proved upper bound of its peak |u⁺| over
    /// S̄⁺ ∩ C_d (`peak`), for sum-abs Σ|θ|.
    pub effort: f64,
    /// The peak |u⁺| enclosed from both sides (max-abs only).
    #[serde(default)]
    pub peak: Option<PeakEffort>,
    /// Solve rounds used.
    pub rounds: usize,
    /// Distinct constraint points in the last LP (S̄⁺ grid points and Σ points).
    pub constraint_points: usize,
    /// Σ points among them.
    pub sigma_points: usize,
    /// The three conditions of the result on the verification grid.
    pub check: ConditionsReport,
    /// The interval certificate of the result, when asked for.
    #[serde(skip_deserializing)]
    pub certificate: Option<Certificate>,
    /// Things the user should know (condition 2 failing, a round budget spent).
    pub warnings: Vec<String>,
}

/// An affine function of θ: c · θ + k.
#[derive(Debug, Clone)]
struct Lin {
    c: Vec<f64>,
    k: f64,
}

impl Lin {
    /// As a sparse row of the cone programs.
    fn affine(&self) -> AffineRow {
        (self.c.iter().copied().enumerate().collect(), self.k)
    }
    fn depends(&self) -> bool {
        self.c.iter().any(|v| *v != 0.0)
    }
    fn value(&self, theta: &[f64]) -> f64 {
        self.k + self.c.iter().zip(theta).map(|(a, b)| a * b).sum::<f64>()
    }
}

/// One constraint set: μ(A(θ)) ≤ limit (or A(θ) = 0 when `equality`, n = 1).
#[derive(Debug, Clone)]
struct MatrixConstraint {
    /// Entries of W A(θ) W⁻¹, row-major.
    a: Vec<Lin>,
    limit: f64,
    /// The check's tolerance on this limit, which the LP grants too: a branch equal to the
    /// limit in exact arithmetic may land an ulp above it in floating point.
    slack: f64,
    equality: bool,
}

struct Design<'a> {
    sys: &'a System,
    /// μ(∂F⁺/∂x) ≤ −c̄ − margin.
    margin: f64,
    /// The check's tolerance on condition 1 (1e-9·max(|c̄|, 1)).
    tolerance: f64,
    /// How far inside condition 3's rank-one jump is aimed (relative to its scale; n ≥ 3,
    /// μ2): 1e-3 at first, ×10 after each proved counterexample of condition 3, since the
    /// least effort puts u⁺ − u⁻ right at 0 along Σ and it bulges above between points.
    sigma_inset: f64,
    n: usize,
    m: usize,
    k: usize,
    program: Program,
    basis: Vec<String>,
}

/// What one point contributes.
#[derive(Clone)]
struct PointRows {
    /// The point.
    x: Vec<f64>,
    /// Condition 1 (and, at Σ, condition 3).
    constraints: Vec<MatrixConstraint>,
    /// u⁺_j(θ) there, for the max-abs effort.
    inputs: Vec<Lin>,
    sigma: bool,
}

impl<'a> Design<'a> {
    fn new(sys: &'a System, opts: &SynthesisOptions) -> Result<Self, SynthesisError> {
        if !(opts.margin.is_finite() && opts.margin >= 0.0) {
            return Err(SynthesisError::Margin(opts.margin));
        }
        let n = sys.n;
        let m = sys.m;
        if m == 0 {
            return Err(SynthesisError::NoInputs);
        }
        let sc = &sys.scenario;
        let region = sc.region_box();
        let sampled: Vec<usize> = (0..n).filter(|&i| region[i][1] > region[i][0]).collect();
        let basis = opts.basis.terms(&sc.states, &sampled);
        if basis.len() * m > MAX_COEFFICIENTS {
            return Err(SynthesisError::TooLarge(basis.len() * m));
        }
        let sym = sys.symbolic();
        let mut graph: Graph = sym.graph.clone();
        let phis: Vec<NodeId> = basis
            .iter()
            .map(|t| {
                graph
                    .parse(t, sym.scope)
                    .map_err(|e| SynthesisError::Basis {
                        term: t.clone(),
                        message: e.message.clone(),
                    })
            })
            .collect::<Result<_, _>>()?;
        let k = phis.len();
        let mut outputs: Vec<NodeId> = sym.jac_open.to_vec();
        for j in 0..m {
            for &phi in &phis {
                for r in 0..n {
                    let col = graph.mul(sym.g[r][j], phi);
                    for c in 0..n {
                        outputs.push(graph.diff(col, c as u32));
                    }
                }
            }
        }
        outputs.extend(&phis);
        for row in sym.g {
            outputs.extend(row);
        }
        outputs.extend(sym.u_minus);
        let program = Program::compile(&graph, &outputs, n);
        Ok(Self {
            sys,
            margin: opts.margin,
            tolerance: 1e-9 * sys.c_bar.abs().max(1.0),
            sigma_inset: 1e-3,
            n,
            m,
            k,
            program,
            basis,
        })
    }

    fn p(&self) -> usize {
        self.m * self.k
    }

    /// W A W⁻¹ applied to each coefficient matrix of an affine matrix.
    fn transformed(&self, a0: &[f64], ak: &[Vec<f64>]) -> Vec<Lin> {
        let n = self.n;
        let norm = &self.sys.norm;
        let mut t0 = vec![0.0; n * n];
        norm.transform(a0, n, &mut t0);
        let mut tk = vec![vec![0.0; n * n]; ak.len()];
        for (src, dst) in ak.iter().zip(&mut tk) {
            norm.transform(src, n, dst);
        }
        (0..n * n)
            .map(|e| Lin {
                c: tk.iter().map(|m| clean(m[e])).collect(),
                k: t0[e],
            })
            .collect()
    }

    fn rows_at(
        &self,
        x: &[f64],
        scratch: &mut crate::core::expr::Scratch,
        buf: &mut [f64],
        sigma_grad: Option<&[f64]>,
    ) -> PointRows {
        let (n, m, k) = (self.n, self.m, self.k);
        let p = self.p();
        self.program.eval_point(scratch, x, buf);
        let nn = n * n;
        let a0 = &buf[..nn];
        let ak: Vec<Vec<f64>> = (0..p)
            .map(|q| buf[nn + q * nn..nn + (q + 1) * nn].to_vec())
            .collect();
        let off = nn + p * nn;
        let phi = &buf[off..off + k];
        let g = &buf[off + k..off + k + n * m];
        let um = &buf[off + k + n * m..off + k + n * m + m];
        let limit = -self.sys.c_bar - self.margin;
        let mut constraints = vec![MatrixConstraint {
            a: self.transformed(a0, &ak),
            limit,
            slack: self.tolerance,
            equality: false,
        }];
        let inputs = (0..m)
            .map(|j| {
                let mut c = vec![0.0; p];
                c[j * k..(j + 1) * k].copy_from_slice(phi);
                Lin { c, k: 0.0 }
            })
            .collect();
        if let Some(grad) = sigma_grad {
            // M(θ) = g (u⁺(θ) − u⁻) ∇Hᵀ.
            let mut m0 = vec![0.0; nn];
            let mut mk = vec![vec![0.0; nn]; p];
            for r in 0..n {
                for c in 0..n {
                    let mut konst = 0.0;
                    for j in 0..m {
                        konst -= g[r * m + j] * um[j];
                        for (q, &ph) in phi.iter().enumerate() {
                            mk[j * k + q][r * n + c] = g[r * m + j] * ph * grad[c];
                        }
                    }
                    m0[r * n + c] = konst * grad[c];
                }
            }
            // Condition 3 gets no slack in the LP (the certificate proves it exactly); only a
            // branch θ cannot move is judged with the check's tolerance.
            constraints.push(MatrixConstraint {
                a: self.transformed(&m0, &mk),
                limit: 0.0,
                slack: 0.0,
                equality: n == 1,
            });
        }
        PointRows {
            x: x.to_vec(),
            constraints,
            inputs,
            sigma: sigma_grad.is_some(),
        }
    }

    /// μ(A(θ)) from the affine entries.
    fn mu_of(&self, a: &[Lin], theta: &[f64]) -> f64 {
        let n = self.n;
        let vals: Vec<f64> = a.iter().map(|l| l.value(theta)).collect();
        // The entries are already transformed by W: the plain measure of the same kind.
        crate::core::model::measure::mu_plain(self.sys.norm.kind, &vals, n)
    }
}

/// How the margin warnings begin (one is kept: the last).
const MARGIN_SAID: &str = "the certificate cannot prove a law right at";

/// The first margin of a design meant to certify: 2% of max(|c̄|, 0.05).
fn margin_step(sys: &System) -> f64 {
    0.02 * sys.c_bar.abs().max(0.05)
}

/// The largest Σ_entries Σ_θ |c| over a point's constraints: how fast its μ can move per
/// unit change of the largest |Δθ|.
fn sensitivity(r: &PointRows) -> f64 {
    r.constraints
        .iter()
        .map(|c| {
            c.a.iter()
                .map(|l| l.c.iter().map(|v| v.abs()).sum::<f64>())
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// Rounds coefficient noise from symbolic simplification to exact zeros.
fn clean(v: f64) -> f64 {
    if v.abs() < 1e-300 { 0.0 } else { v }
}

fn bits_key(r: &PointRows) -> Vec<u64> {
    let mut key = Vec::new();
    for c in &r.constraints {
        key.push(c.limit.to_bits());
        key.push(c.equality as u64);
        for l in &c.a {
            key.push(l.k.to_bits());
            key.extend(l.c.iter().map(|v| v.to_bits()));
        }
    }
    for l in &r.inputs {
        key.extend(l.c.iter().map(|v| v.to_bits()));
    }
    key
}

/// c · θ + k as an LP expression.
fn lin_expr(l: &Lin, theta: &[Variable]) -> Expression {
    let mut e = Expression::from(l.k);
    for (q, &c) in l.c.iter().enumerate() {
        if c != 0.0 {
            e.add_mul(c, theta[q]);
        }
    }
    e
}

/// A new variable t with t ≥ |e| (two inequalities).
fn abs_bound(
    vars: &mut ProblemVariables,
    cons: &mut Vec<good_lp::Constraint>,
    e: Expression,
) -> Variable {
    let t = vars.add(variable().min(0.0));
    cons.push((e.clone() - t).leq(0.0));
    cons.push((-e - t).leq(0.0));
    t
}

/// Adds μ(A(θ)) ≤ limit (μ1/μ∞ over the already transformed entries) to the LP.
fn add_matrix_constraint(
    vars: &mut ProblemVariables,
    cons: &mut Vec<good_lp::Constraint>,
    theta: &[Variable],
    mc: &MatrixConstraint,
    n: usize,
    columns: bool,
) {
    let lin_expr = |l: &Lin| lin_expr(l, theta);
    if mc.equality {
        for l in &mc.a {
            if l.depends() {
                cons.push(lin_expr(l).eq(0.0));
            }
        }
        return;
    }
    for b in 0..n {
        let diag = &mc.a[b * n + b];
        let mut e = lin_expr(diag);
        let mut any = diag.depends();
        // The branch's value where it does not depend on θ.
        let mut fixed = diag.k;
        for o in (0..n).filter(|&o| o != b) {
            let entry = if columns {
                &mc.a[o * n + b]
            } else {
                &mc.a[b * n + o]
            };
            if entry.depends() {
                e += abs_bound(vars, cons, lin_expr(entry));
                any = true;
            } else {
                e += entry.k.abs();
                fixed += entry.k.abs();
            }
        }
        // A branch θ cannot move is only kept when it fails beyond the check's tolerance, so
        // the LP reports infeasible exactly when the check would fail.
        let tolerance = mc.slack.max(1e-9 * mc.limit.abs().max(1.0));
        if any {
            cons.push(e.leq(mc.limit + mc.slack));
        } else if fixed > mc.limit + tolerance {
            cons.push(e.leq(mc.limit));
        }
    }
}

fn solve_lp(
    design: &Design<'_>,
    rows: &[PointRows],
    opts: &SynthesisOptions,
) -> Result<(Vec<f64>, f64), SynthesisError> {
    if design.sys.norm.kind == NormKind::Two {
        return solve_socp(design, rows, opts);
    }
    let p = design.p();
    let n = design.n;
    let columns = design.sys.norm.kind == NormKind::One;
    let mut vars = ProblemVariables::new();
    let b = opts.coefficient_bound;
    let theta: Vec<Variable> = (0..p)
        .map(|_| vars.add(variable().min(-b).max(b)))
        .collect();
    let mut cons = Vec::new();
    for r in rows {
        for mc in &r.constraints {
            add_matrix_constraint(&mut vars, &mut cons, &theta, mc, n, columns);
        }
    }
    let objective: Expression = match opts.objective {
        Objective::SumAbs => {
            let mut obj = Expression::from(0.0);
            for &t in &theta {
                obj += abs_bound(&mut vars, &mut cons, Expression::from(t));
            }
            obj
        }
        Objective::MaxAbs => {
            let peak = vars.add(variable().min(0.0));
            let mut seen: HashSet<Vec<u64>> = HashSet::new();
            for r in rows.iter().filter(|r| !r.sigma) {
                for l in &r.inputs {
                    if !seen.insert(l.c.iter().map(|v| v.to_bits()).collect()) {
                        continue;
                    }
                    let e = lin_expr(l, &theta);
                    cons.push((e.clone() - peak).leq(0.0));
                    cons.push((-e - peak).leq(0.0));
                }
            }
            // A small Σ|θ| term picks the sparsest of equally small peaks.
            let mut obj = Expression::from(peak);
            for &t in &theta {
                let s = abs_bound(&mut vars, &mut cons, Expression::from(t));
                obj.add_mul(1e-9, s);
            }
            obj
        }
    };
    let mut model = vars.minimise(objective.clone()).using(good_lp::microlp);
    for c in cons {
        model.add_constraint(c);
    }
    match model.solve() {
        Ok(sol) => {
            let th: Vec<f64> = theta.iter().map(|&t| sol.value(t)).collect();
            Ok((th, objective.eval_with(&sol)))
        }
        Err(good_lp::ResolutionError::Infeasible) => Err(SynthesisError::Infeasible {
            basis: String::new(),
            limits: String::new(),
            reason: String::new(),
            hint: String::new(),
        }),
        Err(good_lp::ResolutionError::Unbounded) => Err(SynthesisError::Solver(
            "unbounded (this should not happen with bounded coefficients)".into(),
        )),
        Err(e) => Err(SynthesisError::Solver(e.to_string())),
    }
}

/// The μ2 (or metric) case as a cone program for clarabel.
///
/// μ2(B) ≤ ℓ for B = W A(θ) W⁻¹ is S = (B + Bᵀ)/2 − ℓ I ⪯ 0, a matrix inequality whose
/// entries are affine in θ: for n = 2 a second-order cone ([`ConeProgram::nsd2`]; n = 1:
/// the scalar B − ℓ ≤ 0), for n ≥ 3 an LMI solved by cutting planes ([`lmi::minimise`]).
/// Condition 3 at a point of Σ (n ≥ 3) is μ2(a bᵀ) = (aᵀb + |a||b|)/2 ≤ 0 for the rank-one
/// jump, i.e. a along −b: linear equalities and one inequality ([`rank_one_jump`]).
/// Variables: θ, then the effort's auxiliaries.
fn solve_socp(
    design: &Design<'_>,
    rows: &[PointRows],
    opts: &SynthesisOptions,
) -> Result<(Vec<f64>, f64), SynthesisError> {
    let p = design.p();
    let n = design.n;
    // The program's limits already include the check's slack: accept λmax ≤ 0 exactly.
    let lmi_opts = LmiOptions {
        tolerance: 0.0,
        // Aim 1e-3 of the rate inside: the cutting planes then stop after a few rounds,
        // and a law that tight would not certify anyway (see `raise_margin`).
        tighten: 1e-3 * (design.sys.c_bar.abs() + design.margin).max(1e-2),
        ..LmiOptions::default()
    };
    // First with condition 3 aimed a hair inside (the certificate proves it exactly); if
    // that has no answer, the exact program decides (so "infeasible" is about it alone).
    let mut outcome = None;
    for inset in [design.sigma_inset, 0.0] {
        let (mut cp, lmis, pinned) = condition_cones(design, rows, inset);
        let (nv, q_obj) = effort_rows(&mut cp, rows, opts, p);
        let r = lmi::minimise(&cp, &lmis, nv, &q_obj, &lmi_opts).map(|sol| {
            let eff = q_obj.iter().zip(&sol.x).map(|(a, b)| a * b).sum();
            (sol.x[..p].to_vec(), eff)
        });
        let done = r.is_ok();
        outcome = Some((r, pinned));
        if done {
            break;
        }
    }
    let (r, pinned_points) = outcome.expect("two attempts");
    r.map_err(|e| match e {
        LmiFailure::Infeasible => SynthesisError::Infeasible {
            basis: String::new(),
            limits: String::new(),
            reason: String::new(),
            hint: String::new(),
        },
        LmiFailure::NotConverged { worst } => SynthesisError::Solver(format!(
            "the cutting planes for the {n}×{n} matrix inequalities stopped with λmax {worst:.3e} above the limit (the law is borderline: try a margin)"
        )),
        LmiFailure::Solver(e) if pinned_points > 0 => SynthesisError::Solver(format!(
            "{e}; at {pinned_points} Σ point(s) ∇H is not along g, so condition 3 asks u⁺ = u⁻ there (μ2 of a rank-one a bᵀ is 0 only for a = −t b): type an H whose gradient is along g on Σ"
        )),
        LmiFailure::Solver(e) => SynthesisError::Solver(e),
    })
}

/// Conditions 1 and 3 at every point as rows, cones and (n ≥ 3) LMIs in θ; condition 3 on
/// the rank-one jump aimed `inset` (relative to its scale) inside. Also: how many Σ points
/// pin u⁺ − u⁻ to 0 (∇H not along g there).
fn condition_cones(
    design: &Design<'_>,
    rows: &[PointRows],
    inset: f64,
) -> (ConeProgram, Vec<SymAffine>, usize) {
    let n = design.n;
    let affine = Lin::affine;
    let minus = |l: &Lin, limit: f64| -> AffineRow {
        let (c, k) = affine(l);
        (c, k - limit)
    };
    let mut cp = ConeProgram::new();
    let mut lmis = Vec::new();
    let mut pinned_points = 0usize;
    for r in rows {
        for mc in &r.constraints {
            let e = |i: usize, j: usize| &mc.a[i * n + j];
            let limit = mc.limit + mc.slack;
            if mc.equality {
                cp.zero(affine(e(0, 0)));
            } else if n == 1 {
                // ℓ − B ≥ 0.
                cp.nonneg(&[scale(-1.0, &minus(e(0, 0), limit))]);
            } else if n == 2 {
                let s12 = combine(0.5, &affine(e(0, 1)), 0.5, &affine(e(1, 0)));
                cp.nsd2(&minus(e(0, 0), limit), &s12, &minus(e(1, 1), limit));
            } else if let Some((b, scale_m)) = (r.sigma && mc.limit == 0.0)
                .then(|| rank_one_row(&mc.a, n))
                .flatten()
            {
                let a = jump_vector(&mc.a, n, &b);
                pinned_points += usize::from(rank_one_jump(&mut cp, &a, &b, scale_m, inset));
            } else {
                lmis.push(SymAffine::from_fn(n, |i, j| {
                    let s = combine(0.5, &affine(e(i, j)), 0.5, &affine(e(j, i)));
                    if i == j { (s.0, s.1 - limit) } else { s }
                }));
            }
        }
    }
    (cp, lmis, pinned_points)
}

/// μ2(a' b̂ᵀ) ≤ 0 for a'(θ) = M(θ) b̂ (= |b| a(θ)): ‖a'‖ ≤ −a'·b̂, which holds iff the
/// part of a' across b̂ is 0 and a'·b̂ ≤ 0 — equalities and one inequality, exact (a cone
/// with no interior would be numerically fragile). The inequality is aimed `inset`·scale
/// inside where θ moves it. True when an equality pins a' (∇H not along g).
fn rank_one_jump(
    cp: &mut ConeProgram,
    a: &[AffineRow],
    b: &[f64],
    scale_m: f64,
    inset: f64,
) -> bool {
    let (along, across) = split_along(a, b, scale_m);
    let pinned = !across.is_empty();
    for r in across {
        cp.zero(r);
    }
    let inset = if along.0.is_empty() {
        0.0
    } else {
        inset * scale_m.max(1.0)
    };
    cp.nonneg(&[(scale(-1.0, &along).0, -along.1 - inset)]);
    pinned
}

/// a'·b̂ and the components of a' − (a'·b̂) b̂ that are not identically 0 (negligible
/// coefficients dropped).
fn split_along(a: &[AffineRow], b: &[f64], scale_m: f64) -> (AffineRow, Vec<AffineRow>) {
    let along = a.iter().zip(b).fold((Vec::new(), 0.0), |acc, (ai, bi)| {
        combine(1.0, &acc, *bi, ai)
    });
    let across = a
        .iter()
        .zip(b)
        .map(|(ai, bi)| negligible_dropped(combine(1.0, ai, -bi, &along), scale_m))
        .filter(|r| !r.0.is_empty() || r.1 != 0.0)
        .collect();
    (negligible_dropped(along, scale_m), across)
}

/// a'(θ) = M(θ) b̂ for a rank-one jump M = a bᵀ with b̂ = b/|b|.
fn jump_vector(m: &[Lin], n: usize, b: &[f64]) -> Vec<AffineRow> {
    let affine = Lin::affine;
    (0..n)
        .map(|i| {
            (0..n).fold((Vec::new(), 0.0), |acc, c| {
                combine(1.0, &acc, b[c], &affine(&m[i * n + c]))
            })
        })
        .collect()
}

/// How many Σ points of the program have ∇H not along g (condition 3 then pins
/// u⁺ − u⁻ to 0 there; only the rank-one μ2 path for n ≥ 3 says so).
fn pinned_sigma_points(design: &Design<'_>, rows: &[PointRows]) -> usize {
    let n = design.n;
    if design.sys.norm.kind != NormKind::Two || n < 3 {
        return 0;
    }
    rows.iter()
        .filter(|r| r.sigma)
        .filter(|r| {
            r.constraints.iter().any(|mc| {
                mc.limit == 0.0
                    && rank_one_row(&mc.a, n).is_some_and(|(b, scale_m)| {
                        !split_along(&jump_vector(&mc.a, n, &b), &b, scale_m)
                            .1
                            .is_empty()
                    })
            })
        })
        .count()
}

/// The effort's auxiliaries and rows (the peak t for max-abs, s_k ≥ |θ_k| for sum-abs)
/// and the bounds |θ| ≤ B: the number of variables and the objective.
fn effort_rows(
    cp: &mut ConeProgram,
    rows: &[PointRows],
    opts: &SynthesisOptions,
    p: usize,
) -> (usize, Vec<f64>) {
    let affine = Lin::affine;
    let n_aux = match opts.objective {
        Objective::MaxAbs => 1,
        Objective::SumAbs => p,
    };
    let nv = p + n_aux;
    let bound = opts.coefficient_bound;
    for q in 0..p {
        cp.nonneg(&[(vec![(q, -1.0)], bound), (vec![(q, 1.0)], bound)]);
    }
    let mut q_obj = vec![0.0; nv];
    match opts.objective {
        Objective::MaxAbs => {
            let t = p;
            q_obj[t] = 1.0;
            let mut seen: HashSet<Vec<u64>> = HashSet::new();
            for r in rows.iter().filter(|r| !r.sigma) {
                for l in &r.inputs {
                    if !seen.insert(l.c.iter().map(|v| v.to_bits()).collect()) {
                        continue;
                    }
                    // t − u ≥ 0 and t + u ≥ 0.
                    let u = affine(l);
                    let tt: AffineRow = (vec![(t, 1.0)], 0.0);
                    cp.nonneg(&[combine(1.0, &tt, -1.0, &u), combine(1.0, &tt, 1.0, &u)]);
                }
            }
        }
        Objective::SumAbs => {
            for k in 0..p {
                q_obj[p + k] = 1.0;
                cp.nonneg(&[
                    (vec![(p + k, 1.0), (k, -1.0)], 0.0),
                    (vec![(p + k, 1.0), (k, 1.0)], 0.0),
                ]);
            }
        }
    }
    (nv, q_obj)
}

/// The row with coefficients (and constant) below 1e-12 of `scale` set to 0: what is left
/// of an exactly cancelling combination after rounding.
fn negligible_dropped(r: AffineRow, scale: f64) -> AffineRow {
    let eps = 1e-12 * scale;
    let mut merged: Vec<(usize, f64)> = Vec::new();
    let mut c = r.0;
    c.sort_by_key(|&(j, _)| j);
    for (j, v) in c {
        match merged.last_mut() {
            Some((k, w)) if *k == j => *w += v,
            _ => merged.push((j, v)),
        }
    }
    let c = merged.into_iter().filter(|(_, v)| v.abs() > eps).collect();
    (c, if r.1.abs() > eps { r.1 } else { 0.0 })
}

/// b̂ with every row of every coefficient matrix of M(θ) a multiple of b̂ (M = a(θ) bᵀ, a
/// rank-one jump with a fixed right factor), and the largest such row's norm (M's scale);
/// None when M is not of that form.
fn rank_one_row(m: &[Lin], n: usize) -> Option<(Vec<f64>, f64)> {
    let p = m[0].c.len();
    let coefficient = |q: usize, i: usize, c: usize| {
        let l = &m[i * n + c];
        if q == p { l.k } else { l.c[q] }
    };
    let row = |q: usize, i: usize| -> Vec<f64> { (0..n).map(|c| coefficient(q, i, c)).collect() };
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut best = (0.0, Vec::new());
    for q in 0..=p {
        for i in 0..n {
            let r = row(q, i);
            let nr = norm(&r);
            if nr > best.0 {
                best = (nr, r);
            }
        }
    }
    let (nb, b) = best;
    if nb == 0.0 || !nb.is_finite() {
        return None;
    }
    let b: Vec<f64> = b.iter().map(|v| v / nb).collect();
    for q in 0..=p {
        for i in 0..n {
            let r = row(q, i);
            let along: f64 = r.iter().zip(&b).map(|(x, y)| x * y).sum();
            let off = r
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - along * y).powi(2))
                .sum::<f64>()
                .sqrt();
            if off > 1e-12 * nb {
                return None;
            }
        }
    }
    Some((b, nb))
}

/// Names the constraint an infeasible LP cannot meet: a branch no coefficient can move that
/// fails beyond the check's tolerance, else the first point whose rows alone are infeasible,
/// else condition 3 against condition 1, else the points jointly.
fn explain_infeasible(design: &Design<'_>, rows: &[PointRows], opts: &SynthesisOptions) -> String {
    let n = design.n;
    let columns = design.sys.norm.kind == NormKind::One;
    // Condition 1 carries the check's slack, condition 3 none.
    let condition1 = if design.margin > 0.0 {
        format!(
            "condition 1 with the design margin (μ(∂F⁺/∂x) ≤ −c̄ − {})",
            design.margin
        )
    } else {
        "condition 1 (μ(∂F⁺/∂x) ≤ −c̄)".to_string()
    };
    let what = |sigma_row: bool, mc: &MatrixConstraint| {
        if sigma_row && mc.slack == 0.0 {
            "condition 3 (μ(g(u⁺ − u⁻)∇Hᵀ) ≤ 0 on Σ)".to_string()
        } else {
            condition1.clone()
        }
    };
    for r in rows {
        for mc in &r.constraints {
            if mc.equality || design.sys.norm.kind == NormKind::Two {
                continue;
            }
            for b in 0..n {
                let entry = |o: usize| {
                    if columns {
                        &mc.a[o * n + b]
                    } else {
                        &mc.a[b * n + o]
                    }
                };
                if (0..n).any(|o| entry(o).depends()) {
                    continue;
                }
                let fixed = entry(b).k
                    + (0..n)
                        .filter(|&o| o != b)
                        .map(|o| entry(o).k.abs())
                        .sum::<f64>();
                if fixed > mc.limit + mc.slack.max(1e-9 * mc.limit.abs().max(1.0)) {
                    return format!(
                        "{} fails at x = {:?}: its {} {} is {fixed} > {} and no coefficient of the basis changes it",
                        what(r.sigma, mc),
                        r.x,
                        if columns { "column" } else { "row" },
                        b + 1,
                        mc.limit
                    );
                }
            }
        }
    }
    for r in rows.iter().take(400) {
        if let Err(SynthesisError::Infeasible { .. }) =
            solve_lp(design, std::slice::from_ref(r), opts)
        {
            return format!(
                "{} cannot be met at x = {:?} by any u⁺ in the span",
                r.constraints
                    .last()
                    .map_or(condition1.clone(), |mc| what(r.sigma, mc)),
                r.x
            );
        }
    }
    let plus_only: Vec<PointRows> = rows.iter().filter(|r| !r.sigma).cloned().collect();
    if plus_only.len() < rows.len() && solve_lp(design, &plus_only, opts).is_ok() {
        return format!("condition 3 on Σ cannot be met together with {condition1} on S̄⁺");
    }
    format!(
        "{condition1} cannot be met at all {} points of S̄⁺ ∩ C_d at once",
        plus_only.len()
    )
}

/// θ rounded to `digits` significant decimal digits of the largest |θ| (a common quantum,
/// so solver noise on the small coefficients becomes 0).
fn round_significant(theta: &[f64], digits: i32) -> Vec<f64> {
    let scale = theta.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return theta.to_vec();
    }
    let e = scale.log10().floor() as i32;
    let q = 10f64.powi(digits - 1 - e);
    theta
        .iter()
        .map(|&v| {
            let r = (v * q).round() / q;
            // + 0.0 turns −0 into 0.
            if r.is_finite() { r + 0.0 } else { v }
        })
        .collect()
}

/// u⁺_j = Σ_k θ_jk φ_k as readable expressions.
fn law_text(sys: &System, basis: &[String], theta: &[f64], m: usize) -> Vec<String> {
    let k = basis.len();
    let sym = sys.symbolic();
    let mut g = sym.graph.clone();
    (0..m)
        .map(|j| {
            let mut acc = g.constant(0.0);
            // Highest terms first, so monomials read as polynomials usually do.
            for (q, term) in basis.iter().enumerate().rev() {
                let c = theta[j * k + q];
                if c == 0.0 {
                    continue;
                }
                let Ok(phi) = g.parse(term, sym.scope) else {
                    continue;
                };
                let t = if c == 1.0 {
                    phi
                } else if c == -1.0 {
                    g.neg(phi)
                } else {
                    let cc = g.constant(c);
                    g.mul(cc, phi)
                };
                acc = g.add(acc, t);
            }
            g.display(acc, &sys.scenario.states)
        })
        .collect()
}

/// The scenario with u⁺ replaced.
pub fn with_u_plus(sc: &Scenario, u_plus: &[String]) -> Scenario {
    let mut s = sc.clone();
    s.u_plus = Some(u_plus.to_vec());
    s
}

/// Designs u⁺ for the scenario: LP on a grid, refined on a finer grid and by the interval
/// certificate.
pub fn synthesize(sc: &Scenario, opts: &SynthesisOptions) -> Result<Synthesis, SynthesisError> {
    let sys = System::new(sc)?;
    let mut run = Refinement::new(sc, &sys, opts)?;
    loop {
        run.rounds += 1;
        if run.rows.is_empty() {
            // No point of S̄⁺ on the design grid: propose u⁺ = 0 and let the certificate judge.
            run.warnings
                .push("S̄⁺ ∩ C_d has no point on the design grid: u⁺ = 0 is proposed (the certificate decides whether it is enough)".into());
            run.theta = vec![0.0; run.design.p()];
            break;
        }
        let (th, eff) = run.solve()?;
        let (th, bad) = run.rounded(th);
        run.theta = th;
        run.effort = eff;
        let again = if bad.is_empty() {
            // The grid holds: certify, and refine on a proved counterexample.
            run.refine_on_certificate()?
        } else {
            run.refine_on_grid(&bad)
        };
        if !again {
            break;
        }
    }
    run.shrink_margin()?;
    run.finish()
}

/// The coefficients' bound a synthesis widens to when |θ| ≤ `coefficient_bound` is what
/// makes the program infeasible (the bound only keeps the program well scaled).
const WIDE_COEFFICIENT_BOUND: f64 = 1e12;

/// Boxes the peak effort's branch-and-bound may evaluate.
const PEAK_BOXES: usize = 20_000;

/// The state of the solve–check–refine loop: the LP's rows (each point once), the check
/// grid's rows (built once: θ only enters through their affine entries), the current θ.
struct Refinement<'a> {
    sc: &'a Scenario,
    sys: &'a System,
    opts: &'a SynthesisOptions,
    /// The options the programs are solved with: the coefficients' bound may be widened.
    lp: SynthesisOptions,
    /// The smallest margin found infeasible: no margin at or above it is tried again.
    margin_cap: f64,
    design: Design<'a>,
    scratch: Scratch,
    buf: Vec<f64>,
    rows: Vec<PointRows>,
    seen: HashSet<Vec<u64>>,
    fine_rows: Vec<PointRows>,
    /// The check's tolerance on a constraint's excess.
    tol: f64,
    theta: Vec<f64>,
    effort: f64,
    rounds: usize,
    certificate: Option<Certificate>,
    warnings: Vec<String>,
}

impl<'a> Refinement<'a> {
    /// The design, the first LP's rows and the check grid's rows.
    fn new(
        sc: &'a Scenario,
        sys: &'a System,
        opts: &'a SynthesisOptions,
    ) -> Result<Self, SynthesisError> {
        let mut design = Design::new(sys, opts)?;
        // μ2 for n ≥ 3 is proved by an enclosure that is never tight at equality: a law
        // meant to be certified starts with the first margin step (see `raise_margin`).
        let preset = opts.certify.is_some()
            && opts.margin == 0.0
            && sys.norm.kind == NormKind::Two
            && sys.n >= 3;
        if preset {
            design.margin = margin_step(sys);
        }
        let mut run = Self {
            sc,
            sys,
            opts,
            lp: opts.clone(),
            margin_cap: f64::INFINITY,
            scratch: design.program.scratch(),
            buf: vec![0.0; design.program.n_outputs()],
            theta: vec![0.0; design.p()],
            design,
            rows: Vec::new(),
            seen: HashSet::new(),
            fine_rows: Vec::new(),
            tol: 1e-9 * sys.c_bar.abs().max(1.0),
            effort: 0.0,
            rounds: 0,
            certificate: None,
            warnings: Vec::new(),
        };
        // The first LP stays small (the simplex is the cost): at most ~300 grid points, 17²
        // in 2-D, 6³ in 3-D; refinement adds what the check grid finds, 256 points a round.
        let coarse = sample_regions(sys, opts.grid, 300.0);
        for x in &coarse.plus {
            let r = run.rows_at(x, None);
            run.push_rows(r);
        }
        for (x, grad) in &coarse.sigma {
            let r = run.rows_at(x, Some(grad));
            run.push_rows(r);
        }
        let fine = sample_regions(sys, opts.verify_grid, 6.0e4);
        let mut fine_rows = Vec::with_capacity(fine.plus.len() + fine.sigma.len());
        for x in &fine.plus {
            fine_rows.push(run.rows_at(x, None));
        }
        for (x, g) in &fine.sigma {
            fine_rows.push(run.rows_at(x, Some(g)));
        }
        run.fine_rows = fine_rows;
        if preset {
            run.warnings.push(format!(
                "{MARGIN_SAID} μ(∂F⁺/∂x) = −c̄ (μ2, n ≥ 3): designed with a margin of {} instead",
                run.design.margin
            ));
        }
        Ok(run)
    }

    /// A point's rows (with ∇H at a point of Σ).
    fn rows_at(&mut self, x: &[f64], grad: Option<&[f64]>) -> PointRows {
        self.design
            .rows_at(x, &mut self.scratch, &mut self.buf, grad)
    }

    /// Adds a point's rows to the LP unless the point is there already.
    fn push_rows(&mut self, r: PointRows) -> bool {
        if self.seen.insert(bits_key(&r)) {
            self.rows.push(r);
            true
        } else {
            false
        }
    }

    /// Solves the program on the LP's rows. Where it is infeasible, what the tool added is
    /// relaxed before "no law" is said: the coefficients' bound is widened to
    /// [`WIDE_COEFFICIENT_BOUND`], then a design margin the user did not ask for is dropped
    /// (condition 1 at −c̄ itself); each relaxation is stated in the warnings, and the error
    /// names the limits that were left.
    fn solve(&mut self) -> Result<(Vec<f64>, f64), SynthesisError> {
        loop {
            match solve_lp(&self.design, &self.rows, &self.lp) {
                Err(SynthesisError::Infeasible { .. })
                    if self.lp.coefficient_bound < WIDE_COEFFICIENT_BOUND =>
                {
                    self.warnings.push(format!(
                        "no law with |θ_k| ≤ {}: the bound was widened to {WIDE_COEFFICIENT_BOUND}",
                        self.lp.coefficient_bound
                    ));
                    self.lp.coefficient_bound = WIDE_COEFFICIENT_BOUND;
                }
                Err(SynthesisError::Infeasible { .. })
                    if self.design.margin > 0.0 && self.opts.margin == 0.0 =>
                {
                    let old = self.design.margin;
                    self.margin_cap = self.margin_cap.min(old);
                    self.set_margin(0.0);
                    self.warnings.retain(|w| !w.starts_with(MARGIN_SAID));
                    self.warnings.push(format!(
                        "{MARGIN_SAID} a margin of {old}: condition 1 with it is infeasible, so the law is designed for μ(∂F⁺/∂x) ≤ −c̄ itself (the certificate may then be undecided where it binds)"
                    ));
                }
                Err(e) => return Err(self.explained(e)),
                Ok(v) => return Ok(v),
            }
        }
    }

    /// Moves every row's condition-1 limit to −c̄ − `new`.
    fn set_margin(&mut self, new: f64) {
        let old = self.design.margin;
        self.design.margin = new;
        for r in self.rows.iter_mut().chain(self.fine_rows.iter_mut()) {
            // Condition 1 is the constraint with the check's slack (condition 3 has none).
            for c in r.constraints.iter_mut().filter(|c| c.slack > 0.0) {
                c.limit -= new - old;
            }
        }
        self.seen = self.rows.iter().map(bits_key).collect();
    }

    /// The limits an infeasible program was solved under, for its message.
    fn limits(&self) -> String {
        let margin = if self.design.margin > 0.0 {
            format!(
                "condition 1 at −c̄ − {} (a design margin)",
                self.design.margin
            )
        } else {
            "condition 1 at −c̄ (no margin)".into()
        };
        format!("|θ_k| ≤ {} and {margin}", self.lp.coefficient_bound)
    }

    /// An infeasible LP explained: which condition cannot be met where, and what to try.
    fn explained(&self, e: SynthesisError) -> SynthesisError {
        let opts = &self.lp;
        match e {
            SynthesisError::Infeasible { .. } => SynthesisError::Infeasible {
                basis: opts.basis.to_string(),
                limits: self.limits(),
                reason: explain_infeasible(&self.design, &self.rows, opts),
                hint: if matches!(opts.basis, Basis::Monomials(d) if d < 3) {
                    "; try a richer basis, e.g. monomials:3, or a smaller C_d".into()
                } else {
                    "; try another basis or a smaller C_d".into()
                },
            },
            other => other,
        }
    }

    /// How far θ = t is from violating the point's constraints: the largest excess over
    /// its tolerance (> 0: violated; NaN where μ is undefined, never a violation). Also the
    /// excess itself.
    fn row_slack(&self, r: &PointRows, t: &[f64]) -> (f64, f64) {
        r.constraints
            .iter()
            .map(|c| {
                let excess = if c.equality {
                    c.a.iter().map(|l| l.value(t).abs()).fold(0.0, f64::max)
                } else {
                    self.design.mu_of(&c.a, t) - c.limit
                };
                // Condition 3 (no slack: the certificate proves it exactly) is judged a
                // thousand times tighter than condition 1: only the Σ points' own
                // bisection error (~1e-16 relative) is forgiven.
                let tolerance = if c.slack == 0.0 && !c.equality {
                    1e-3 * self.tol
                } else {
                    self.tol
                };
                (excess - tolerance, excess)
            })
            .fold(
                (f64::NEG_INFINITY, f64::NEG_INFINITY),
                |(s, e), (s2, e2)| {
                    if s2 > s { (s2, e2) } else { (s, e) }
                },
            )
    }

    /// The points of `set` where θ = t violates a constraint by more than the tolerance, as
    /// (excess, index), worst first.
    fn violations(&self, set: &[PointRows], t: &[f64]) -> Vec<(f64, usize)> {
        self.violations_among(set, t, 0..set.len())
    }

    /// [`Self::violations`] over the given indices of `set` only.
    fn violations_among(
        &self,
        set: &[PointRows],
        t: &[f64],
        among: impl Iterator<Item = usize>,
    ) -> Vec<(f64, usize)> {
        let mut v: Vec<(f64, usize)> = among
            .filter_map(|i| {
                let (slack, excess) = self.row_slack(&set[i], t);
                (slack > 0.0).then_some((excess, i))
            })
            .collect();
        v.sort_by(|a, b| b.0.total_cmp(&a.0));
        v
    }

    /// The effort of a θ on the LP's own points, to compare roundings with the optimum.
    fn effort_of(&self, t: &[f64]) -> f64 {
        match self.opts.objective {
            Objective::SumAbs => t.iter().map(|v| v.abs()).sum(),
            Objective::MaxAbs => self
                .rows
                .iter()
                .filter(|r| !r.sigma)
                .flat_map(|r| r.inputs.iter().map(|l| l.value(t).abs()))
                .fold(0.0, f64::max),
        }
    }

    /// The shortest decimal rounding of the LP's θ that still passes the check grid at
    /// (nearly) the optimal effort, or θ itself; with the check grid's violations.
    fn rounded(&self, th: Vec<f64>) -> (Vec<f64>, Vec<(f64, usize)>) {
        let optimum = self.effort_of(&th);
        // A rounding moves each entry of a point's matrices by at most ‖Δθ‖∞ Σ|c|, and μ
        // (any of the three) by at most the sum of the entries' moves: points that far
        // from violating at θ need no second look.
        let fine_slack: Vec<f64> = self
            .fine_rows
            .iter()
            .map(|r| self.row_slack(r, &th).0)
            .collect();
        let gain: Vec<f64> = self.fine_rows.iter().map(sensitivity).collect();
        (1..=15)
            .map(|d| round_significant(&th, d))
            .find_map(|t| {
                if self.effort_of(&t) > optimum * (1.0 + 1e-6) + 1e-12 {
                    return None;
                }
                // Not worse than the LP on its own points (certificate points among them).
                if !self.violations(&self.rows, &t).is_empty() {
                    return None;
                }
                let dt = t
                    .iter()
                    .zip(&th)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let near = (0..self.fine_rows.len()).filter(|&i| {
                    let bound = fine_slack[i] + dt * gain[i];
                    bound > 0.0 || bound.is_nan()
                });
                let b = self.violations_among(&self.fine_rows, &t, near);
                b.is_empty().then_some((t, b))
            })
            .unwrap_or_else(|| {
                let b = self.violations(&self.fine_rows, &th);
                (th.iter().map(|v| v + 0.0).collect(), b)
            })
    }

    /// The check grid's violated points join the LP (up to 256, worst first); false when
    /// the rounds are spent or nothing new could be added.
    fn refine_on_grid(&mut self, bad: &[(f64, usize)]) -> bool {
        if self.rounds >= self.opts.max_rounds {
            self.warnings.push(format!(
                "{} check-grid points still violate the conditions after {} rounds",
                bad.len(),
                self.rounds
            ));
            return false;
        }
        let mut added = 0;
        // The check grid's rows are already built: they join the LP as they are.
        for &(_, i) in bad.iter().take(256) {
            if self.push_rows(self.fine_rows[i].clone()) {
                added += 1;
            }
        }
        if added == 0 {
            self.warnings.push(
                "the check grid's violations are already in the LP (solver tolerance)".into(),
            );
            return false;
        }
        true
    }

    /// Certifies the current law; a proved counterexample of condition 1 or 3 joins the
    /// LP (true: solve again). False when there is nothing to refine on.
    fn refine_on_certificate(&mut self) -> Result<bool, SynthesisError> {
        let Some(copts) = &self.opts.certify else {
            return Ok(false);
        };
        let text = law_text(self.sys, &self.design.basis, &self.theta, self.design.m);
        let cand = System::new(&with_u_plus(self.sc, &text))?;
        let cert = match certify::certify(&cand, copts) {
            Ok(cert) => cert,
            Err(e) => {
                self.warnings.push(format!("not certified: {e}"));
                return Ok(false);
            }
        };
        let cx = cert.counterexample.clone();
        let tight = cert.verdict == certify::Verdict::Undecided
            && cert
                .obstacles
                .iter()
                .any(|(o, _)| *o == certify::Obstacle::Margin);
        self.certificate = Some(cert);
        if tight && cx.is_none() && self.rounds < self.opts.max_rounds && self.raise_margin() {
            self.certificate = None;
            return Ok(true);
        }
        let Some(cx) = cx.filter(|cx| cx.condition != 2 && self.rounds < self.opts.max_rounds)
        else {
            return Ok(false);
        };
        // A jump right at 0 along Σ: aim further inside from now on.
        let deeper = cx.condition == 3 && self.design.sigma_inset < 1e-1;
        if deeper {
            self.design.sigma_inset *= 10.0;
        }
        // Condition 1: the point joins S̄⁺'s rows; condition 3: Σ's, with ∇H there (H does
        // not depend on u⁺).
        let grad = (cx.condition == 3).then(|| {
            let mut g = vec![0.0; self.sys.n];
            self.sys.evaluator().grad_h(&cx.x, &mut g);
            g
        });
        let r = self.rows_at(&cx.x, grad.as_deref());
        if !self.push_rows(r) && !deeper {
            return Ok(false);
        }
        self.certificate = None;
        Ok(true)
    }

    /// The least-effort law meets condition 1 with equality at its binding points, where
    /// no enclosure can prove it: design for μ(∂F⁺/∂x) ≤ −c̄ − margin instead, the margin
    /// 2% of max(|c̄|, 0.05) at first and doubled each time, up to 16% (false: at the cap).
    /// Every row's condition-1 limit moves with it.
    fn raise_margin(&mut self) -> bool {
        let step = margin_step(self.sys);
        let old = self.design.margin;
        let mut new = if old < step { step } else { 2.0 * old };
        // Below a margin found infeasible: halfway to it, while that still moves.
        if new >= self.margin_cap {
            new = 0.5 * (old + self.margin_cap);
        }
        if new > 8.0 * step + 1e-12 || new - old < step / 8.0 {
            return false;
        }
        self.set_margin(new);
        self.warnings.retain(|w| !w.starts_with(MARGIN_SAID));
        self.warnings.push(format!(
            "{MARGIN_SAID} μ(∂F⁺/∂x) = −c̄ where it binds: designed with a margin of {new} instead"
        ));
        true
    }

    /// A certified law designed with a margin m the user did not ask for: the law for m/4 is
    /// tried, then (if the certificate does not prove it) the one for m/2, and the smallest
    /// margin whose law is certified (with headroom in the certificate's budget) is kept, so
    /// that the law costs little more effort than the certificate needs; the warning states
    /// the margin kept.
    fn shrink_margin(&mut self) -> Result<(), SynthesisError> {
        let certified = self
            .certificate
            .as_ref()
            .is_some_and(|c| c.verdict == certify::Verdict::Certified);
        let Some(copts) = self.opts.certify.clone() else {
            return Ok(());
        };
        if self.opts.margin > 0.0 || self.design.margin == 0.0 || !certified {
            return Ok(());
        }
        // With headroom: proved within 8 bisections and half the boxes less than the
        // refinement's budget, so that every certificate the playground runs (depth 40)
        // proves the law kept too.
        let copts = CertifyOptions {
            max_depth: copts.max_depth.saturating_sub(8),
            max_boxes: copts.max_boxes / 2,
            ..copts
        };
        let start = self.design.margin;
        for fraction in [0.25, 0.5] {
            let (margin, theta, effort) = (self.design.margin, self.theta.clone(), self.effort);
            self.set_margin(start * fraction);
            let candidate = solve_lp(&self.design, &self.rows, &self.lp)
                .ok()
                .map(|(th, eff)| (self.rounded(th), eff))
                .filter(|((_, bad), _)| bad.is_empty())
                .map(|((th, _), eff)| (th, eff));
            let cert = match &candidate {
                Some((th, _)) => {
                    let text = law_text(self.sys, &self.design.basis, th, self.design.m);
                    let cand = System::new(&with_u_plus(self.sc, &text))?;
                    certify::certify(&cand, &copts).ok()
                }
                None => None,
            };
            match (candidate, cert) {
                (Some((th, eff)), Some(c)) if c.verdict == certify::Verdict::Certified => {
                    self.theta = th;
                    self.effort = eff;
                    self.certificate = Some(c);
                    break;
                }
                _ => {
                    self.set_margin(margin);
                    self.theta = theta;
                    self.effort = effort;
                }
            }
        }
        if self.design.margin < start {
            self.warnings.retain(|w| !w.starts_with(MARGIN_SAID));
            self.warnings.push(format!(
                "{MARGIN_SAID} μ(∂F⁺/∂x) = −c̄ where it binds: designed with a margin of {}, the smaller of {start}/4 and {start}/2 whose law the certificate proves",
                self.design.margin
            ));
        }
        Ok(())
    }

    /// The final law checked on the check grid's budget and certified (unless the last
    /// round's certificate stands).
    fn finish(mut self) -> Result<Synthesis, SynthesisError> {
        let m = self.design.m;
        let u_plus = law_text(self.sys, &self.design.basis, &self.theta, m);
        let final_sys = System::new(&with_u_plus(self.sc, &u_plus))?;
        let check = self.final_check(&final_sys);
        let pinned = pinned_sigma_points(&self.design, &self.rows);
        if pinned > 0 && !check.holds {
            self.warnings.push(format!(
                "at {pinned} Σ point(s) ∇H is not along g, so condition 3 asks u⁺ = u⁻ there (μ2 of a rank-one a bᵀ is 0 only for a = −t b): type an H whose gradient is along g on Σ"
            ));
        }
        // Certified even where the LP's grid met no point of S̄⁺: a grid can miss a small S⁺.
        if self.certificate.is_none()
            && let Some(copts) = &self.opts.certify
            && let Ok(cert) = certify::certify(&final_sys, copts)
        {
            self.certificate = Some(cert);
        }
        let certificate = self.certificate;
        // A certificate asked for and not given (the certifier refused the system) is not a
        // certified law.
        let asked = self.opts.certify.is_some();
        let holds = check.holds
            && match &certificate {
                Some(c) => c.verdict == certify::Verdict::Certified,
                None => !asked,
            };
        if check.holds && !holds {
            self.warnings.push(format!(
                "the law holds on the check grid but the certificate says {}: it is not reported as holding",
                certificate.as_ref().map_or("nothing", |c| c.verdict.as_str())
            ));
        }
        let k = self.design.k;
        let peak =
            (self.opts.objective == Objective::MaxAbs).then(|| peak_effort(&final_sys, PEAK_BOXES));
        let effort = match (&peak, self.opts.objective) {
            (Some(p), _) => p.upper,
            (None, Objective::SumAbs) => self.theta.iter().map(|v| v.abs()).sum(),
            (None, Objective::MaxAbs) => 0.0,
        };
        Ok(Synthesis {
            holds,
            u_plus,
            basis: self.design.basis.clone(),
            theta: (0..m)
                .map(|j| self.theta[j * k..(j + 1) * k].to_vec())
                .collect(),
            objective: self.opts.objective,
            effort,
            peak,
            rounds: self.rounds,
            constraint_points: self.rows.len(),
            sigma_points: self.rows.iter().filter(|r| r.sigma).count(),
            check,
            certificate,
            warnings: self.warnings,
        })
    }

    /// The conditions of the final law on a grid with the check grid's budget
    /// (check_conditions alone would go to 4e6 points); warns where condition 2 fails.
    fn final_check(&mut self, final_sys: &System) -> ConditionsReport {
        let opts = self.opts;
        let d = final_sys
            .scenario
            .region_box()
            .iter()
            .filter(|r| r[1] > r[0])
            .count()
            .max(1);
        let per = opts
            .verify_grid
            .min(6.0e4f64.powf(1.0 / d as f64).floor() as usize)
            .max(2);
        if per < opts.verify_grid {
            self.warnings.push(format!(
                "the check grid was capped at {per} points per axis (at most 6e4 points in {d}-D), not the {} asked for",
                opts.verify_grid
            ));
        }
        let check = analysis::check_conditions(final_sys, per);
        if let Some(c2) = check.conditions.get(1)
            && !c2.holds
        {
            self.warnings.push(format!(
                "condition 2 fails (worst μ(∂F⁻/∂x) = {:.4} at {:?}): u⁺ cannot fix S̄⁻; change u⁻, c̄ or C_d",
                c2.worst.unwrap_or(f64::NAN),
                c2.at.clone().unwrap_or_default()
            ));
        }
        check
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_parses_monomials_and_functions() {
        assert_eq!("monomials:3".parse::<Basis>(), Ok(Basis::Monomials(3)));
        assert_eq!(
            "x2, atan2(x1, x2) ,x1^2".parse::<Basis>(),
            Ok(Basis::Functions(vec![
                "x2".into(),
                "atan2(x1, x2)".into(),
                "x1^2".into()
            ]))
        );
        assert!("x1,,x2".parse::<Basis>().is_err());
        let names = vec!["x1".to_string(), "x2".to_string()];
        assert_eq!(
            Basis::Monomials(2).terms(&names, &[0, 1]),
            vec!["1", "x1", "x2", "x1^2", "x1*x2", "x2^2"]
        );
    }
}
