//! Where the LP is built and solved (μ1/μ∞): each point's rows as linear inequalities with
//! one auxiliary |a_rc| bound per θ-dependent off-diagonal entry; the 2-norm goes to
//! [`super::two_norm`].

use std::collections::HashSet;

use good_lp::{Expression, ProblemVariables, Solution, SolverModel, Variable, variable};

use super::rows::{Design, Lin, MatrixConstraint, PointRows};
use super::two_norm::solve_socp;
use super::{Objective, SynthesisError, SynthesisOptions};
use crate::core::model::measure::NormKind;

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

pub(super) fn solve_lp(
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
