//! Analysis over grids: what the sampled state space says (evidence for the eye and for
//! the design loop; proofs live in [`crate::core::verify`]).
//!
//! - [`grid`] — the 2-D [`Slice`] and μ/H maps over it;
//! - [`regions`] — S⁺/S⁻/Σ classification, area fractions, Σ polylines and Σ points;
//! - [`sliding`] — Σ's vertices classified by σ± (crossing, attractive or repulsive
//!   sliding);
//! - [`closed_loop`] — the switched closed loop's field and plotted Jacobian block;
//!   [`nullclines`] — the zero sets of its plotted components; [`equilibria`](mod@equilibria) — its
//!   equilibria in the plane (Newton from a grid of seeds);
//! - [`linearization`] — an equilibrium's type, eigenvalues and eigenvectors in the plane;
//! - [`conditions`] — the three conditions of Theorem 3 over a grid of C_d;
//! - [`sampling`] — the report at one point and region-sorted samples of C_d;
//! - [`projection`] — for n > 2, the worst μ over the hidden states at each point of a plane;
//! - [`wgsl`] — the same maps as a generated fragment shader (f32, for the GPU heatmap; WebGL2
//!   runs it too).
//!
//! Imports [`crate::core::expr`] and [`crate::core::model`] only; never `design`, `verify`
//! or `sim` (checked by the layering test).

pub mod closed_loop;
pub mod conditions;
pub mod equilibria;
pub mod grid;
pub mod linearization;
pub mod nullclines;
pub mod projection;
pub mod regions;
pub mod sampling;
pub mod sliding;
pub mod wgsl;

pub use closed_loop::{closed_field, plane_jacobian};
pub use conditions::{
    ConditionResult, ConditionsCheck, ConditionsReport, SAMPLES_PER_AXIS, check_conditions,
    parameter_samples,
};
pub use equilibria::{Equilibrium, equilibria};
pub use grid::{Grid, Slice, h_grid, h_map, h_row, lerp, mu_map, mu_row};
pub use nullclines::{NullclineLines, Nullclines};
pub use projection::{Hidden, Projection, project};
pub use regions::{
    Fractions, Region, bisect_sigma, classify, fractions, sigma_on_edge, sigma_polylines,
};
pub use sampling::{PointReport, RegionSamples, measure_at, sample_regions};
pub use sliding::{SigmaKind, classify_sigma};
