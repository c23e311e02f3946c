//! Linear matrix inequalities S(x) = S₀ + Σ_j x_j S_j ⪯ 0 of any size, in pure Rust (both
//! targets), by cutting planes on second-order cones.
//!
//! A 1×1 LMI is a linear row and a 2×2 one a second-order cone (`ConeProgram::nsd2`):
//! those are added as they are, exactly. For n ≥ 3 the program starts from the necessary
//! conditions that every diagonal entry is ≤ 0 and the cuts below at the variables' origin,
//! is solved by clarabel, and wherever
//! S(x*) still has an eigenvalue above the target the cuts Vᵀ S(x) V ⪯ 0 join it, V the
//! top eigenvector of S(x*) with the second, and with the third (again 2×2 cones). Every cut is implied by S ⪯ 0, so
//! every program solved is a relaxation of the true one: when a relaxation is infeasible,
//! so are the LMIs.
//!
//! Cutting planes approach the feasible set from outside, so the cuts aim at a slightly
//! tightened target S ⪯ −δ I and the iteration stops once every λmax(S(x*)) ≤ `tolerance`
//! (the caller's acceptance, which may be 0): an answer is always feasible to that
//! tolerance. When the tightened LMIs are infeasible, δ shrinks once; infeasibility is only
//! reported when the untightened relaxation is infeasible too (else: not converged).

use nalgebra::{DMatrix, SymmetricEigen};

use crate::core::design::cone::{AffineRow, ConeFailure, ConeProgram, scale};

/// A symmetric matrix whose entries are affine in the variables: the upper triangle, row by
/// row (`(0,0), (0,1), …, (0,n−1), (1,1), …`).
#[derive(Debug, Clone)]
pub struct SymAffine {
    /// The size.
    pub n: usize,
    /// The n(n+1)/2 entries of the upper triangle.
    pub upper: Vec<AffineRow>,
}

impl SymAffine {
    /// From a function giving entry (i, j) for i ≤ j.
    pub fn from_fn(n: usize, mut entry: impl FnMut(usize, usize) -> AffineRow) -> Self {
        let mut upper = Vec::with_capacity(n * (n + 1) / 2);
        for i in 0..n {
            for j in i..n {
                upper.push(entry(i, j));
            }
        }
        Self { n, upper }
    }

    /// Entry (i, j) (either order).
    pub fn entry(&self, i: usize, j: usize) -> &AffineRow {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        &self.upper[i * self.n - i * (i + 1) / 2 + j]
    }

    /// S(x).
    pub fn value(&self, x: &[f64]) -> DMatrix<f64> {
        let eval = |r: &AffineRow| r.1 + r.0.iter().map(|&(j, c)| c * x[j]).sum::<f64>();
        DMatrix::from_fn(self.n, self.n, |i, j| eval(self.entry(i, j)))
    }

    /// Vᵀ S(x) V for the columns a, b of V: the 2×2 compression, entries affine in x.
    fn compressed(&self, a: &[f64], b: &[f64], n_vars: usize) -> [AffineRow; 3] {
        let mut acc = [
            vec![0.0; n_vars + 1],
            vec![0.0; n_vars + 1],
            vec![0.0; n_vars + 1],
        ];
        for i in 0..self.n {
            for j in 0..self.n {
                let (c, k) = self.entry(i, j);
                let w = [a[i] * a[j], a[i] * b[j], b[i] * b[j]];
                for (dst, w) in acc.iter_mut().zip(w) {
                    if w == 0.0 {
                        continue;
                    }
                    dst[n_vars] += w * k;
                    for &(v, cv) in c {
                        dst[v] += w * cv;
                    }
                }
            }
        }
        acc.map(|d| {
            let c = d[..n_vars]
                .iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(j, &v)| (j, v))
                .collect();
            (c, d[n_vars])
        })
    }
}

/// Shifts an affine row by a constant.
fn shifted(r: &AffineRow, by: f64) -> AffineRow {
    (r.0.clone(), r.1 + by)
}

/// How the cutting planes run.
#[derive(Debug, Clone, Copy)]
pub struct LmiOptions {
    /// λmax(S(x)) ≤ this is accepted (≥ 0).
    pub tolerance: f64,
    /// The tightening δ of the target S ⪯ −δ I (> 0; shrunk a thousandfold when the
    /// tightened LMIs are infeasible).
    pub tighten: f64,
    /// Solves at most.
    pub max_rounds: usize,
}

impl Default for LmiOptions {
    fn default() -> Self {
        Self {
            tolerance: 0.0,
            tighten: 1e-6,
            max_rounds: 80,
        }
    }
}

/// A solution and what it took.
#[derive(Debug, Clone)]
pub struct LmiSolution {
    /// The minimiser found.
    pub x: Vec<f64>,
    /// Cone programs solved.
    pub rounds: usize,
    /// Eigenvector cuts added.
    pub cuts: usize,
    /// max λmax(S(x)) over the LMIs (≤ the tolerance).
    pub worst: f64,
}

/// Why the LMIs have no answer.
#[derive(Debug, Clone, PartialEq)]
pub enum LmiFailure {
    /// A relaxation of the LMIs is infeasible, so they are.
    Infeasible,
    /// The rounds ran out with λmax still above the tolerance.
    NotConverged {
        /// The largest λmax(S(x*)) left.
        worst: f64,
    },
    /// The cone solver failed otherwise.
    Solver(String),
}

/// λmax of S and its eigenvectors, largest eigenvalue first.
fn eigen_sorted(s: DMatrix<f64>) -> (f64, Vec<Vec<f64>>) {
    let n = s.nrows();
    let eig = SymmetricEigen::new(s);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let vectors = order
        .iter()
        .map(|&k| eig.eigenvectors.column(k).iter().copied().collect())
        .collect();
    (eig.eigenvalues[order[0]], vectors)
}

/// λmax(S(x)) and the cuts there: the compressions on the top eigenvector paired with each
/// of the next two (both implied by S ⪯ 0; two cuts a round roughly halve the rounds).
fn eigen_cuts(s: &SymAffine, x: &[f64], n_vars: usize) -> (f64, Vec<[AffineRow; 3]>) {
    let (lmax, v) = eigen_sorted(s.value(x));
    let cuts = v
        .iter()
        .skip(1)
        .take(2)
        .map(|other| s.compressed(&v[0], other, n_vars))
        .collect();
    (lmax, cuts)
}

/// Minimises q·x subject to `base` (rows and cones) and S_i(x) ⪯ 0 for every LMI.
pub fn minimise(
    base: &ConeProgram,
    lmis: &[SymAffine],
    n_vars: usize,
    q: &[f64],
    opts: &LmiOptions,
) -> Result<LmiSolution, LmiFailure> {
    let solver = |e: ConeFailure| match e {
        ConeFailure::Infeasible => LmiFailure::Infeasible,
        ConeFailure::Solver(s) => LmiFailure::Solver(s),
    };
    // The exact part: small LMIs as rows and cones.
    let mut exact = base.clone();
    let mut large = Vec::new();
    for s in lmis {
        match s.n {
            0 => {}
            1 => exact.nonneg(&[scale(-1.0, &s.upper[0])]),
            2 => exact.nsd2(s.entry(0, 0), s.entry(0, 1), s.entry(1, 1)),
            _ => large.push(s),
        }
    }
    // The first cuts: each diagonal entry ≤ 0 (rows), and the eigenvector cuts at the
    // origin of the variables (the 2×2 principal blocks would be n(n−1)/2 cones an LMI,
    // mostly idle).
    let mut cuts: Vec<[AffineRow; 3]> = Vec::new();
    let origin = vec![0.0; n_vars];
    for s in &large {
        exact.nonneg(
            &(0..s.n)
                .map(|i| scale(-1.0, s.entry(i, i)))
                .collect::<Vec<_>>(),
        );
        cuts.extend(eigen_cuts(s, &origin, n_vars).1);
    }
    let initial = cuts.len();
    let mut delta = if large.is_empty() { 0.0 } else { opts.tighten };
    let mut rounds = 0;
    loop {
        rounds += 1;
        let mut cp = exact.clone();
        for [s11, s12, s22] in &cuts {
            cp.nsd2(&shifted(s11, delta), s12, &shifted(s22, delta));
        }
        let x = match cp.minimise(n_vars, q) {
            Ok(x) => x,
            Err(ConeFailure::Infeasible) if delta > 0.0 => {
                // The tightened target may be what is infeasible: loosen it once, then
                // ask whether the untightened relaxation is (which proves the LMIs
                // infeasible) or the LMIs are merely too close to the limit.
                if delta >= opts.tighten && rounds < opts.max_rounds {
                    delta *= 1e-3;
                    continue;
                }
                let mut relaxed = exact.clone();
                for [s11, s12, s22] in &cuts {
                    relaxed.nsd2(s11, s12, s22);
                }
                return match relaxed.minimise(n_vars, q) {
                    Ok(_) => Err(LmiFailure::NotConverged { worst: f64::NAN }),
                    Err(e) => Err(solver(e)),
                };
            }
            Err(e) => return Err(solver(e)),
        };
        let mut worst = f64::NEG_INFINITY;
        let mut fresh = Vec::new();
        for s in &large {
            let (lmax, new) = eigen_cuts(s, &x, n_vars);
            worst = worst.max(lmax);
            if lmax + delta > 0.0 {
                fresh.extend(new);
            }
        }
        // The exact part holds to the solver's accuracy; the large LMIs to the tolerance.
        if large.is_empty() || worst <= opts.tolerance {
            return Ok(LmiSolution {
                x,
                rounds,
                cuts: cuts.len() - initial,
                worst,
            });
        }
        if rounds >= opts.max_rounds {
            return Err(LmiFailure::NotConverged { worst });
        }
        cuts.extend(fresh);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// S(x) = A − x I: λmax(A) − x ≤ 0, so min x is λmax(A).
    #[test]
    fn the_smallest_shift_is_the_largest_eigenvalue() {
        let a = [
            [1.0, 2.0, 0.5, -1.0],
            [2.0, -3.0, 1.0, 0.0],
            [0.5, 1.0, 0.25, 2.0],
            [-1.0, 0.0, 2.0, 1.5],
        ];
        let s = SymAffine::from_fn(4, |i, j| {
            (if i == j { vec![(0, -1.0)] } else { vec![] }, a[i][j])
        });
        let sol = minimise(&ConeProgram::new(), &[s], 1, &[1.0], &LmiOptions::default()).unwrap();
        let exact = SymmetricEigen::new(DMatrix::from_fn(4, 4, |i, j| a[i][j]))
            .eigenvalues
            .max();
        assert!(sol.x[0] >= exact - 1e-9, "{} vs {exact}", sol.x[0]);
        assert!(sol.x[0] <= exact + 1e-5, "{} vs {exact}", sol.x[0]);
    }

    #[test]
    fn an_infeasible_lmi_is_reported_infeasible() {
        // diag(1, 1, 1) + x·diag(1, −1, 0) ⪯ 0 cannot hold (the last entry is 1).
        let s = SymAffine::from_fn(3, |i, j| match (i, j) {
            (0, 0) => (vec![(0, 1.0)], 1.0),
            (1, 1) => (vec![(0, -1.0)], 1.0),
            (2, 2) => (vec![], 1.0),
            _ => (vec![], 0.0),
        });
        let r = minimise(&ConeProgram::new(), &[s], 1, &[0.0], &LmiOptions::default());
        assert_eq!(r.unwrap_err(), LmiFailure::Infeasible);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

        /// min x s.t. A − x P ⪯ 0 with P = L Lᵀ ≻ 0 is the largest generalised eigenvalue,
        /// λmax(L⁻¹ A L⁻ᵀ), computed here independently by Cholesky and a symmetric
        /// eigensolver; the answer must be feasible and within 1e-5 of it.
        #[test]
        fn the_generalised_eigenvalue_is_found(
            n in 3usize..=5,
            a in proptest::collection::vec(-3.0f64..3.0, 25),
            l in proptest::collection::vec(-1.0f64..1.0, 25),
        ) {
            let am = DMatrix::from_fn(n, n, |i, j| a[i.min(j) * 5 + i.max(j)]);
            let lm = DMatrix::from_fn(n, n, |i, j| {
                if i == j { 1.0 + l[i * 5 + j].abs() } else if j < i { l[i * 5 + j] } else { 0.0 }
            });
            let pm = &lm * lm.transpose();
            let s = SymAffine::from_fn(n, |i, j| (vec![(0, -pm[(i, j)])], am[(i, j)]));
            let sol = minimise(&ConeProgram::new(), std::slice::from_ref(&s), 1, &[1.0], &LmiOptions::default())
                .unwrap();
            let li = lm.clone().try_inverse().unwrap();
            let reference = SymmetricEigen::new(&li * &am * li.transpose()).eigenvalues.max();
            let lmax = SymmetricEigen::new(s.value(&sol.x)).eigenvalues.max();
            proptest::prop_assert!(lmax <= 1e-9, "λmax {lmax} at the answer");
            proptest::prop_assert!((sol.x[0] - reference).abs() <= 1e-5 * reference.abs().max(1.0),
                "{} vs {reference} ({} rounds, {} cuts)", sol.x[0], sol.rounds, sol.cuts);
        }
    }
}
