//! Proofs on boxes: everything here either proves a claim for every point of a box with
//! outward-rounded interval arithmetic or says why it could not.
//!
//! - [`certify`] — the measures as expressions, the `Enclosure`, the exact test of
//!   condition 3 and the resumable branch-and-bound `Certifier`;
//! - [`invariance`] — Nagumo's condition on the faces of a box and the `BoxGrower`;
//! - [`robust`] — the disturbance tube (gain bound by enclosures) and the rate under a
//!   mis-measured switching function.
//!
//! Imports [`crate::core::expr`] and [`crate::core::model`]; never the analysis grid, the
//! design layer, the simulator or anything outside `core` (checked by the layering test).

pub mod certify;
pub mod invariance;
pub mod robust;
