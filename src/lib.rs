//! contraction-lab: a design playground for nonlinear control by contraction theory.
//!
//! See `ARCHITECTURE.md` for the layering. [`core`] is the pure math; [`jobs`] the work that
//! outlives a frame (threads, web workers, slices per frame; egui-free); [`ui`] the egui views
//! shared by the desktop app, the browser build and the headless renderer ([`render`]);
//! [`cli`] the command-line front end.

// Lints: the `[lints]` table in Cargo.toml, and this nursery lint, for the whole library:
// a `&mut` a function never writes through makes each caller hold a unique borrow for
// nothing (the egui and rerun code bases enable it).
#![warn(clippy::needless_pass_by_ref_mut)]

pub mod cli;
pub mod core;
pub mod jobs;
pub mod render;
pub mod ui;
