//! The hosts: what the native window and the web page provide the app (a `Platform` each),
//! the GPU preview both draw with, and the browser's workers, URL and panic display. Part
//! of the binary, not the library: it is where the target is known (`cfg(target_arch)`).
//!
//! - [`native`] — `NativePlatform`: threads, file dialogs, files by path;
//! - [`web`] — `WebPlatform`: downloads and uploads, the page title, `data-*` reports;
//!   [`workers`] — the Web Workers that answer the jobs' requests (`worker_serve`, the
//!   worker's entry point, is exported from here); [`url`] — the scenario in the URL hash;
//!   [`panic`] — a panic shown over the canvas;
//! - [`gpu_preview`] — `GpuPreview`, the heatmap's preview on the window's wgpu device;
//!   [`error`] — an error and its causes on one line.

pub mod error;
pub mod gpu_preview;
#[cfg(not(target_arch = "wasm32"))]
pub mod native;
#[cfg(target_arch = "wasm32")]
pub mod panic;
#[cfg(target_arch = "wasm32")]
pub mod url;
#[cfg(target_arch = "wasm32")]
pub mod web;
#[cfg(target_arch = "wasm32")]
pub mod workers;
