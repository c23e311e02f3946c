//! Small conic programs for clarabel, written row by row: nonnegative rows, equalities and
//! 2×2 matrix inequalities, which are second-order cones:
//! [[s11, s12], [s12, s22]] ⪯ 0 ⇔ −(s11 + s22) ≥ ‖(s11 − s22, 2 s12)‖.
//! Used by the μ2 synthesis of u⁺ and the metric search (both pure Rust, both in wasm).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

/// Σ c_j x_j + k, with the coefficients sparse as (variable, value).
pub(crate) type AffineRow = (Vec<(usize, f64)>, f64);

/// a·x for an affine row.
pub fn scale(a: f64, x: &AffineRow) -> AffineRow {
    (x.0.iter().map(|&(j, v)| (j, a * v)).collect(), a * x.1)
}

/// a·x + b·y for affine rows.
pub(crate) fn combine(a: f64, x: &AffineRow, b: f64, y: &AffineRow) -> AffineRow {
    let (mut c, k) = scale(a, x);
    let (cy, ky) = scale(b, y);
    c.extend(cy);
    (c, k + ky)
}

/// Why a cone program has no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum ConeFailure {
    /// Proved (or almost proved) primal infeasible.
    Infeasible,
    /// Anything else the solver reported.
    Solver(String),
}

/// Rows of s = b − A x with s in a product of cones, in the order they were added.
#[derive(Debug, Default, Clone)]
pub struct ConeProgram {
    ti: Vec<usize>,
    tj: Vec<usize>,
    tv: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    zero: Vec<AffineRow>,
}

impl ConeProgram {
    /// An empty program.
    pub fn new() -> Self {
        Self::default()
    }

    /// The slack s = k + c·x, that is A row −c and b = k.
    fn row(&mut self, r: &AffineRow) {
        let i = self.b.len();
        // One entry per variable, zeros dropped (a combination may cancel).
        let mut c = r.0.clone();
        c.sort_by_key(|&(j, _)| j);
        let mut k = 0;
        while k < c.len() {
            let j = c[k].0;
            let mut v = 0.0;
            while k < c.len() && c[k].0 == j {
                v += c[k].1;
                k += 1;
            }
            if v != 0.0 {
                self.ti.push(i);
                self.tj.push(j);
                self.tv.push(-v);
            }
        }
        self.b.push(r.1);
    }

    /// Each row ≥ 0.
    pub(crate) fn nonneg(&mut self, rows: &[AffineRow]) {
        for r in rows {
            self.row(r);
        }
        self.cones.push(NonnegativeConeT(rows.len()));
    }

    /// The row = 0 (equalities go last, in one zero cone).
    pub fn zero(&mut self, r: AffineRow) {
        self.zero.push(r);
    }

    /// [[s11, s12], [s12, s22]] ⪯ 0.
    pub(crate) fn nsd2(&mut self, s11: &AffineRow, s12: &AffineRow, s22: &AffineRow) {
        self.row(&combine(-1.0, s11, -1.0, s22));
        self.row(&combine(1.0, s11, -1.0, s22));
        self.row(&scale(2.0, s12));
        self.cones.push(SecondOrderConeT(3));
    }

    /// first ≥ ‖(rest)‖: a second-order cone of dimension `rows.len()`.
    pub fn soc(&mut self, rows: &[AffineRow]) {
        for r in rows {
            self.row(r);
        }
        self.cones.push(SecondOrderConeT(rows.len()));
    }

    /// Minimises q·x over `n_vars` variables (the program stays as it is: cutting planes
    /// solve it again with more rows).
    pub fn minimise(&self, n_vars: usize, q: &[f64]) -> Result<Vec<f64>, ConeFailure> {
        let mut p = self.clone();
        let zero = std::mem::take(&mut p.zero);
        if !zero.is_empty() {
            for r in &zero {
                p.row(r);
            }
            p.cones.push(ZeroConeT(zero.len()));
        }
        let a = CscMatrix::new_from_triplets(p.b.len(), n_vars, p.ti, p.tj, p.tv);
        let pq = CscMatrix::<f64>::zeros((n_vars, n_vars));
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&pq, q, &a, &p.b, &p.cones, settings)
            .map_err(|e| ConeFailure::Solver(format!("{e:?}")))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                Err(ConeFailure::Infeasible)
            }
            other => Err(ConeFailure::Solver(format!("clarabel stopped: {other:?}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_2x2_matrix_inequality_bounds_the_largest_eigenvalue() {
        // min −x s.t. [[x − 3, 1], [1, x − 3]] ⪯ 0: λmax = x − 3 + 1 ≤ 0, so x = 2.
        let mut p = ConeProgram::new();
        let diag: AffineRow = (vec![(0, 1.0)], -3.0);
        p.nsd2(&diag, &(vec![], 1.0), &diag);
        let x = p.minimise(1, &[-1.0]).unwrap();
        approx::assert_relative_eq!(x[0], 2.0, epsilon = 1e-6);
    }
}
