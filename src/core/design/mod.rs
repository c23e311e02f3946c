//! The design assistant: from a plant to a certified law, and from a law to code.
//!
//! - [`synthesis`] — u⁺ = Σθ_kφ_k by LP (μ1/μ∞), second-order cones (μ2/metrics, n = 2) or
//!   LMIs (μ2, n ≥ 3), refined on a check grid and on the certificate's counterexamples;
//! - [`cone`] — small conic programs for clarabel, row by row;
//! - [`lmi`] — linear matrix inequalities of any size by cutting planes on those cones;
//! - [`weights`] — diagonal weights by compass search on log-weights;
//! - [`metric`] — a metric P for n = 2 by bisection on the rate over cone programs;
//! - [`codegen`] — the switched law as C99 / Python / Rust source, the tool's evaluation step by step;
//! - [`effort`] — a law's peak effort over S̄⁺ ∩ C_d, proved from above by intervals.
//!
//! The top of the core: may import every other core layer, never the UI, the renderer or
//! the CLI.

pub mod codegen;
pub mod cone;
pub mod effort;
pub mod lmi;
pub mod metric;
pub mod synthesis;
pub mod weights;
