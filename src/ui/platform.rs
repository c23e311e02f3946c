//! What the host platform provides: threads natively, URL and storage on the web, files
//! to save, the GPU's preview textures, the headless renderer's synchronous stand-in.
//! The part the jobs need (threads and workers) is the jobs layer's [`Executor`]: every
//! `Platform` is one.

use crate::core::analysis::Slice;
use crate::core::model::system::System;
use crate::jobs::{Executor, Reply, Request};

/// A heatmap for the host's GPU to draw: μ + c̄ of the open (or closed) loop of `system`
/// over an nx×ny grid of `slice`, coloured as the heatmap with the symmetric `scale`.
#[derive(Debug, Clone, Copy)]
pub struct GpuHeatmapRequest<'a> {
    /// The system (an edit not adopted yet, in the preview).
    pub system: &'a System,
    /// The window and the hidden states' values.
    pub slice: &'a Slice,
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// The closed loop (F⁺ where H > 0, F⁻ elsewhere) instead of the open loop.
    pub closed: bool,
    /// The colour map's scale.
    pub scale: f64,
}

/// What the host platform provides (threads natively, URL and storage on the web). `spawn`,
/// `workers` and `post` are an [`Executor`]'s, declared here so that a host implements one
/// trait; the jobs get them through the impl below.
pub trait Platform {
    /// Runs a job on another thread; returns false where threads are unavailable (web), in
    /// which case the playground advances jobs a few rows per frame.
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool;
    /// How many workers (other instances of this program: Web Workers) take
    /// [`Request`]s now; 0 where there are none or none has started yet.
    fn workers(&self) -> usize {
        0
    }
    /// Whether a worker's reply asks for a frame by itself (web: it wakes egui), so that the
    /// playground need not repaint continuously while only workers compute.
    fn wakes_on_reply(&self) -> bool {
        false
    }
    /// Sends a request to the least busy worker; its answer arrives through the handle.
    fn post(&self, _request: &Request) -> Option<Box<dyn Reply>> {
        None
    }
    /// Publishes a shareable link for the scenario (web: the URL hash). Returns the link.
    fn share(&self, _scenario_toml: &str) -> Option<String> {
        None
    }
    /// Shows the scenario's name where the platform can (web: the page title).
    fn show_title(&self, _title: &str) {}
    /// Publishes an outcome for automation and assistive tools (web: a `data-KEY`
    /// attribute on the page body, e.g. `data-certificate="certified"`).
    fn report(&self, _key: &str, _value: &str) {}
    /// Saves a file the user asked for (native: the path it came from, else a save
    /// dialog; web: a download). Returns what to tell the user now; a dialog's outcome comes
    /// later through [`Self::take_saved`].
    fn save_file(&self, _file: SaveRequest) -> Result<String, String> {
        Err("saving files is not available here".into())
    }
    /// Where a save dialog's file went (or why it did not), once the dialog closed.
    fn take_saved(&self) -> Option<Result<String, String>> {
        None
    }
    /// Starts picking a scenario file to open (web: an upload); false where the platform has
    /// no picker, in which case the playground offers a path field.
    fn pick_scenario(&self) -> bool {
        false
    }
    /// A picked file (name, text), once it has been read.
    fn take_picked(&self) -> Option<(String, String)> {
        None
    }
    /// Reads a scenario file by path (native).
    fn read_scenario(&self, _path: &str) -> Result<String, String> {
        Err("opening files by path is not available here".into())
    }
    /// Draws a heatmap on the host's GPU into a texture egui can show, where there is one
    /// (the desktop's wgpu device, the page's WebGL2); None where there is not. The heatmap
    /// previews an edit with it while the edit waits to be adopted (a slider being dragged;
    /// where workers compute, a typed edit's analysis is asked of them instead).
    fn gpu_heatmap(
        &self,
        _request: &GpuHeatmapRequest<'_>,
    ) -> Option<Result<egui::TextureId, String>> {
        None
    }
    /// The GPU that [`Self::gpu_heatmap`] draws on, in words.
    fn gpu_name(&self) -> Option<String> {
        None
    }
    /// How often the session is saved: eframe's 30 s where it saves on closing too; the web
    /// host says 1 s, since there the save on closing never comes (eframe 0.37 listens for an
    /// "onbeforeunload" event, which is named "beforeunload") and a reload keeps what the last
    /// periodic save wrote.
    fn auto_save_interval(&self) -> std::time::Duration {
        std::time::Duration::from_secs(30)
    }
}

/// A file to save: its suggested name (after the scenario), MIME type and bytes, and the
/// path to write without asking (a scenario opened from a file, saved back with Ctrl+S).
#[derive(Debug, Clone)]
pub struct SaveRequest {
    /// Suggested file name, e.g. `example_1-decay.svg`.
    pub name: String,
    /// MIME type (the web download's).
    pub mime: &'static str,
    /// The content.
    pub bytes: Vec<u8>,
    /// Write here without a dialog (a folder: the file goes into it under `name`).
    pub path: Option<String>,
    /// What the user typed in the path field, if anything: a dialog starts in this folder,
    /// and where no dialog can appear the file goes there (else the working directory).
    pub folder: Option<String>,
}

impl SaveRequest {
    /// A file to save through the dialog (or download).
    pub fn new(name: String, mime: &'static str, bytes: Vec<u8>) -> Self {
        Self {
            name,
            mime,
            bytes,
            path: None,
            folder: None,
        }
    }
}

/// A platform without threads or files (headless renderer, tests).
pub struct NoPlatform;

impl Platform for NoPlatform {
    fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
        false
    }
}

/// A platform that runs jobs synchronously to completion (headless rendering, tests).
pub struct Synchronous;

impl Platform for Synchronous {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        job();
        true
    }
}

/// A platform's threads and workers are what the jobs run on.
impl<P: Platform + ?Sized> Executor for P {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        Platform::spawn(self, job)
    }

    fn workers(&self) -> usize {
        Platform::workers(self)
    }

    fn post(&self, request: &Request) -> Option<Box<dyn Reply>> {
        Platform::post(self, request)
    }
}
