//! The egui layer, shared by the desktop app, the browser build and the headless renderer.
//! The pure math lives in [`crate::core`]; this layer may use egui and egui_plot, never
//! wgpu directly (checked by the layering test).
//!
//! - [`playground`] — the state: [`Playground`] (persistent settings of every view) and its
//!   live [`Model`] (the system on screen, its analysis, the jobs, the [`PendingEdit`]),
//!   rebuilt on every edit; the frame (panels, tabs, menus, shortcuts) and what the user
//!   asks for, carried out;
//! - [`views`] — the panels, one file each, `&Model` in and an action out; [`widgets`] —
//!   what every view draws alike (the kept trajectory pairs are [`crate::jobs::pairs`]);
//! - the work that outlives a frame (the analysis, the conditions, the design's jobs, the
//!   workers' requests) is [`crate::jobs`]'s; the UI starts and polls it;
//! - [`platform`] — what the host provides ([`Platform`]: threads, workers, files, links,
//!   reports, the GPU preview);
//! - [`figure`] (figures as PNG/SVG), [`report`] (the design report), [`history`]
//!   (undo/redo), [`plotctl`] (zoom, limits, rectangles), [`colormap`] (μ and the pairs'
//!   colours), [`text`] (number
//!   formatting), [`typeset`] (expressions with sub- and superscripts), [`shortcuts`] (the
//!   keyboard shortcuts and their sheet), [`app`] (the
//!   eframe app).

pub mod app;
pub mod colormap;
pub mod csv;
pub mod figure;
pub mod history;
pub mod platform;
pub mod playground;
pub mod plotctl;
pub mod report;
pub mod shortcuts;
pub mod text;
pub mod typeset;
pub mod views;
pub mod widgets;

pub use crate::core::model::link::{decode_scenario, encode_scenario};
pub use crate::jobs::pairs::{PairResult, simulate_pair};
pub use platform::{GpuHeatmapRequest, NoPlatform, Platform, SaveRequest, Synchronous};
pub use playground::{
    DesignState, EDIT_PAUSE_SECS, FigureFormat, Model, PendingEdit, Playground, Preview, SweepMap,
    Tab,
};
pub use text::{number, number_short, plain, point, undefined_points};
pub use widgets::{ink, stale_marker, working};
