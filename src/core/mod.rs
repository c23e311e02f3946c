//! The pure math core: no egui, eframe or wgpu here (checked by `tests/it/layering.rs`).
//!
//! One folder per layer, bottom up; each imports only layers listed before it, with the
//! exceptions said below the list:
//!
//! 1. [`expr`] — the expression language: parse, graph (symbolic ∂), compile (points),
//!    interval (boxes);
//! 2. [`model`] — matrix measures, the scenario format, the compiled system, the shipped
//!    scenarios;
//! 3. [`analysis`] — maps over a 2-D slice, Σ, the S⁺/S⁻ classification and the three
//!    conditions on a grid of C_d (sampling: evidence, never a proof);
//! 4. [`sim`] — the event-driven Filippov simulator (`simulate`, DOPRI5, DOP853);
//! 5. [`verify`] — proofs on boxes: the certificate, forward invariance, robustness;
//! 6. [`design`] — synthesis of u⁺, weights, metrics, and code generation.
//!
//! `analysis` and `sim` sit side by side (neither imports the other); `verify` imports
//! neither; `design` may use all of them.

pub mod analysis;
pub mod design;
pub mod expr;
pub mod model;
pub mod sim;
pub mod verify;
