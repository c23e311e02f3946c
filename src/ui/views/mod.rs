//! The panels, one file each: every view owns its persistent settings (serde) and draws
//! itself from the [`Model`](crate::ui::Model) with `ui`, returning what it asks of the
//! playground as an action (never writing the model); the plot views also draw a
//! [`Figure`](crate::ui::figure::Figure) of themselves without controls.
//!
//! - [`editor`] — the system editor (left panel);
//! - [`heatmap`] — the μ map with S⁺/S⁻/Σ, C_d and the certificate overlay;
//! - [`phase`] — the phase portrait of the closed loop with the pairs;
//! - [`decay`] — |x(t) − y(t)| against K e^(−ct)|x₀ − y₀|;
//! - [`timeplot`] — x(t), u(t), H(t) of the selected pair;
//! - [`conditions`] — the three conditions on C_d;
//! - [`design`] — the design assistant (synthesis, certificate, boxes, margins);
//! - [`params`] — the parameter plane: where the conditions are proved over ranges;
//! - [`pairs`] — the trajectory pairs (bottom panel).

pub mod conditions;
pub mod decay;
pub mod design;
pub mod editor;
pub mod heatmap;
pub mod pairs;
pub mod params;
pub mod phase;
pub mod timeplot;
