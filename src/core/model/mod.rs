//! The model: what a scenario *is*, before anything is computed over it.
//!
//! - [`measure`] — matrix measures μ1, μ2, μ∞ (closed forms, weighted, metric) and their
//!   active branches;
//! - [`sigma_pm`] — σ± = ∇H·F± and what they say of a point of Σ (crossing, sliding),
//!   for the analysis and the simulator alike;
//! - [`scenario`] — the TOML scenario format and its validation;
//! - [`param`] — a parameter: its nominal value and the plant's uncertainty range;
//! - [`system`] — a scenario compiled: F± = f + g·u±, the Jacobians, H and its gradient,
//!   the discontinuity list, a point `Evaluator`;
//! - [`discontinuity`] — where f, g, u± or H may jump over C_d (`Discontinuity`, re-exported
//!   by [`system`]);
//! - [`link`] — a scenario's TOML in a share link (deflated, base64url; the older
//!   percent-encoded links still read);
//! - [`shipped`] — the scenarios shipped in `assets/scenarios/`, by file stem.
//!
//! Imports only [`crate::core::expr`].

pub mod discontinuity;
pub mod link;
pub mod measure;
pub mod param;
pub mod scenario;
pub mod shipped;
pub mod sigma_pm;
pub mod system;
