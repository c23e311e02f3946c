//! Analysis over grids: what the sampled state space says (evidence for the eye and for
//! the design loop; proofs live in [`crate::core::verify`]).
//!
//! - [`grid`] — the 2-D [`Slice`] and μ/H maps over it;
//! - [`sigma`] — S⁺/S⁻/Σ classification, area fractions, Σ polylines and Σ points;
//! - [`linearization`] — an equilibrium's type, eigenvalues and eigenvectors in the plane;
//! - [`conditions`] — the three conditions of Theorem 3 over a grid of C_d;
//! - [`sampling`] — the report at one point and region-sorted samples of C_d;
//! - [`projection`] — for n > 2, the worst μ over the hidden states at each point of a plane;
//! - [`wgsl`] — the same maps as a generated fragment shader (f32, for the GPU heatmap; WebGL2
//!   runs it too).
//!
//! Imports [`crate::core::expr`] and [`crate::core::model`] only; never `design`, `verify`
//! or `sim` (checked by the layering test).

pub mod conditions;
pub mod grid;
pub mod linearization;
pub mod projection;
pub mod sampling;
pub mod sigma;
pub mod wgsl;

pub use conditions::{ConditionResult, ConditionsCheck, ConditionsReport, check_conditions};
pub use grid::{Grid, Slice, h_map, h_row, lerp, mu_map, mu_row};
pub use projection::{Hidden, Projection, project};
pub use sampling::{PointReport, RegionSamples, measure_at, sample_regions};
pub use sigma::{
    Fractions, Region, bisect_sigma, classify, fractions, sigma_on_edge, sigma_polylines,
};
