//! Why a program has no solution: the constraint an infeasible LP cannot meet, in words.

use super::lp::solve_lp;
use super::rows::{Design, MatrixConstraint, PointRows};
use super::{SynthesisError, SynthesisOptions};
use crate::core::model::measure::NormKind;

/// Names the constraint an infeasible LP cannot meet: a branch no coefficient can move that
/// fails beyond the check's tolerance, else the first point whose rows alone are infeasible,
/// else condition 3 against condition 1, else the points jointly.
pub(super) fn explain_infeasible(
    design: &Design<'_>,
    rows: &[PointRows],
    opts: &SynthesisOptions,
) -> String {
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
