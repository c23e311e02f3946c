//! The pure math core: no egui, eframe or wgpu here (checked by `tests/it/layering.rs`).
//!
//! Layers, bottom up: [`expr`] (parse, differentiate, compile) → [`measure`] (matrix
//! measures) → [`scenario`] (TOML) → [`system`] (compiled F±, Jacobians, H) → [`analysis`]
//! (maps, Σ, conditions) and [`sim`] (Filippov integration) → [`interval`] and [`certify`]
//! (proofs on boxes), [`invariance`] → [`synthesis`], [`weights`], [`metric`], [`cone`]
//! (design) → [`robust`] (disturbance tube, measurement margin) and [`codegen`] (controller
//! source). [`reference`](mod@reference) holds the shipped scenarios and reference problems.

pub mod analysis;
pub mod certify;
pub mod codegen;
pub mod cone;
pub mod expr;
pub mod interval;
pub mod invariance;
pub mod measure;
pub mod metric;
pub mod reference;
pub mod robust;
pub mod scenario;
pub mod sim;
pub mod synthesis;
pub mod system;
pub mod weights;
