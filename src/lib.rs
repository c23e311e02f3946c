//! contraction-lab: a design playground for nonlinear control by contraction theory.
//!
//! See `ARCHITECTURE.md` for the layering. [`core`] is the pure math; [`ui`] the egui views
//! shared by the desktop app, the browser build and the headless renderer ([`render`]);
//! [`cli`] the command-line front end.

// Numerical kernels index several arrays in lockstep; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]
#![warn(missing_docs)]

pub mod cli;
pub mod core;
pub mod render;
pub mod ui;
