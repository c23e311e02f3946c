//! The constraint rows at a point: the Jacobian of F⁺ as an affine function of θ
//! (`Design`), condition 1 and (on Σ) condition 3 as `MatrixConstraint`s on it (`PointRows`).

use super::{MAX_COEFFICIENTS, SynthesisError, SynthesisOptions};
use crate::core::design::cone::AffineRow;
use crate::core::expr::{Graph, NodeId, Program};
use crate::core::model::system::System;

/// An affine function of θ: c · θ + k.
#[derive(Debug, Clone)]
pub(super) struct Lin {
    pub(super) c: Vec<f64>,
    pub(super) k: f64,
}

impl Lin {
    /// As a sparse row of the cone programs.
    pub(super) fn affine(&self) -> AffineRow {
        (self.c.iter().copied().enumerate().collect(), self.k)
    }
    pub(super) fn depends(&self) -> bool {
        self.c.iter().any(|v| *v != 0.0)
    }
    pub(super) fn value(&self, theta: &[f64]) -> f64 {
        self.k + self.c.iter().zip(theta).map(|(a, b)| a * b).sum::<f64>()
    }
}

/// One constraint set: μ(A(θ)) ≤ limit (or A(θ) = 0 when `equality`, n = 1).
#[derive(Debug, Clone)]
pub(super) struct MatrixConstraint {
    /// Entries of W A(θ) W⁻¹, row-major.
    pub(super) a: Vec<Lin>,
    pub(super) limit: f64,
    /// The check's tolerance on this limit, which the LP grants too: a branch equal to the
    /// limit in exact arithmetic may land an ulp above it in floating point.
    pub(super) slack: f64,
    pub(super) equality: bool,
}

pub(super) struct Design<'a> {
    pub(super) sys: &'a System,
    /// μ(∂F⁺/∂x) ≤ −c̄ − margin.
    pub(super) margin: f64,
    /// The check's tolerance on condition 1 (1e-9·max(|c̄|, 1)).
    pub(super) tolerance: f64,
    /// How far inside condition 3's rank-one jump is aimed (relative to its scale; n ≥ 3,
    /// μ2): 1e-3 at first, ×10 after each proved counterexample of condition 3, since the
    /// least effort puts u⁺ − u⁻ right at 0 along Σ and it bulges above between points.
    pub(super) sigma_inset: f64,
    pub(super) n: usize,
    pub(super) m: usize,
    pub(super) k: usize,
    pub(super) program: Program,
    pub(super) basis: Vec<String>,
}

/// What one point contributes.
#[derive(Clone)]
pub(super) struct PointRows {
    /// The point.
    pub(super) x: Vec<f64>,
    /// Condition 1 (and, at Σ, condition 3).
    pub(super) constraints: Vec<MatrixConstraint>,
    /// u⁺_j(θ) there, for the max-abs effort.
    pub(super) inputs: Vec<Lin>,
    pub(super) sigma: bool,
}

impl<'a> Design<'a> {
    pub(super) fn new(sys: &'a System, opts: &SynthesisOptions) -> Result<Self, SynthesisError> {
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
        // The plant's ∂f/∂x: rows at (x, p) for a design over the parameters' box.
        let mut outputs: Vec<NodeId> = sym.jac_plant_open.to_vec();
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
        let program = Program::compile_with_params(&graph, &outputs, n, &sys.nominal_params());
        Ok(Self {
            sys,
            margin: opts.margin,
            tolerance: 1e-9 * sys.c_bar().abs().max(1.0),
            sigma_inset: 1e-3,
            n,
            m,
            k,
            program,
            basis,
        })
    }

    pub(super) fn p(&self) -> usize {
        self.m * self.k
    }

    /// W A W⁻¹ applied to each coefficient matrix of an affine matrix.
    pub(super) fn transformed(&self, a0: &[f64], ak: &[Vec<f64>]) -> Vec<Lin> {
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

    pub(super) fn rows_at(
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
        let limit = -self.sys.c_bar() - self.margin;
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
    pub(super) fn mu_of(&self, a: &[Lin], theta: &[f64]) -> f64 {
        let n = self.n;
        let vals: Vec<f64> = a.iter().map(|l| l.value(theta)).collect();
        // The entries are already transformed by W: the plain measure of the same kind.
        crate::core::model::measure::mu_plain(self.sys.norm.kind, &vals, n)
    }
}

/// The largest Σ_entries Σ_θ |c| over a point's constraints: how fast its μ can move per
/// unit change of the largest |Δθ|.
pub(super) fn sensitivity(r: &PointRows) -> f64 {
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

pub(super) fn bits_key(r: &PointRows) -> Vec<u64> {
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
