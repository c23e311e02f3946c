//! The model: what a scenario *is*, before anything is computed over it.
//!
//! - [`measure`] — matrix measures μ1, μ2, μ∞ (closed forms, weighted, metric) and their
//!   active branches;
//! - [`filippov`] — σ± = ∇H·F± and what they say of a point of Σ (crossing, sliding),
//!   for the analysis and the simulator alike;
//! - [`scenario`] — the TOML scenario format and its validation;
//! - [`system`] — a scenario compiled: F± = f + g·u±, the Jacobians, H and its gradient,
//!   the discontinuity list, a point `Evaluator`;
//! - [`reference`](mod@reference) — the shipped scenarios and reference problems returning
//!   `(problem, exact_solution)`.
//!
//! Imports only [`crate::core::expr`].

pub mod filippov;
pub mod measure;
pub mod reference;
pub mod scenario;
pub mod system;
