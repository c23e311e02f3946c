//! Proofs on boxes: everything here either proves a claim for every point of a box with
//! outward-rounded interval arithmetic or says why it could not.
//!
//! - [`error`] — `CertifyError`, the setup errors every proof here shares;
//! - [`measure_expressions`] — the measures as expressions of the graph (`mu_branches`, the
//!   automatic H's `switching_form` and `switching_branches`, vectors and covectors in the
//!   weighted norm's coordinates), to be enclosed over boxes;
//! - [`enclosure`] — the `Enclosure` of expressions over boxes, how a measure is enclosed
//!   from its outputs, and the λmax proof `sym_lambda_max`;
//! - [`spectral`] — the top eigenpair of an interval symmetric matrix (a proved spectral gap,
//!   the unit eigenvector's enclosure, ∇λmax): the automatic μ2 H for n ≥ 3 on Σ;
//! - [`rank_one`] — the exact test of condition 3 on the rank-one jump;
//! - [`certify`] — the certificate: a box's judgement, counterexamples and the resumable
//!   branch-and-bound `Certifier`;
//! - [`guard`] — whether the conditions hold on one box, by bisection within a budget (the
//!   projection map's proof for every hidden state);
//! - [`invariance`] — Nagumo's condition on the faces of a box and the `BoxGrower`;
//! - [`robust`] — the disturbance tube (gain bound by enclosures) and the rate under a
//!   mis-measured switching function;
//! - [`sweep`] — the parameter plane: cells of two parameters (or one and c̄) proved or
//!   refuted over C_d × the cell with their proved rates; the resumable `Sweep`, `merge`.
//!
//! Imports [`crate::core::expr`] and [`crate::core::model`]; never the analysis grid, the
//! design layer, the simulator or anything outside `core` (checked by the layering test).

pub mod certify;
pub mod enclosure;
pub mod error;
pub mod guard;
pub mod invariance;
pub mod measure_expressions;
pub mod rank_one;
pub mod robust;
pub mod spectral;
pub mod sweep;
