//! Headless rendering: the same egui views as the app, drawn through egui-wgpu into an
//! offscreen texture and written as PNG (or the same drawing as SVG), with no window and no
//! display server. Runs on any wgpu adapter, including lavapipe (Debian
//! `mesa-vulkan-drivers`) on a CPU-only machine.
//!
//! - this file: the vocabulary ([`View`], [`Format`], [`RenderOptions`], [`parse_views`],
//!   [`RenderError`]);
//! - [`gpu`]: the offscreen device, [`Headless`]: a figure uploaded, drawn, read back;
//! - [`gpu_map`]: the μ heatmap computed and coloured by a generated fragment shader
//!   ([`GpuMap`]);
//! - [`figures`]: a scenario's figure set ([`render_scenario`], [`render_with`]);
//! - [`csv`]: the data behind each view ([`view_data_csv`]);
//! - [`manifest`]: `manifest.json` and the [`CertificateSummary`] the CLI prints too.

pub mod csv;
pub mod figures;
pub mod gpu;
pub mod gpu_map;
pub mod manifest;

use std::path::PathBuf;

use serde::Serialize;

pub use csv::view_data_csv;
pub use figures::{render_scenario, render_with};
pub use gpu::Headless;
pub use gpu_map::{GpuMap, GpuMaps, MapStyle, ScreenMap};
pub use manifest::{BoxCounts, CertificateSummary, Manifest};

use crate::ui::Tab;

/// A view that can be rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum View {
    /// μ heatmap with S+/S-/Σ/C_d.
    Heatmap,
    /// Phase portrait with the pair.
    Phase,
    /// |x − y| against the bound.
    Decay,
    /// The conditions panel.
    Conditions,
    /// The heatmap with the interval certificate's boxes over C_d.
    Certificate,
    /// x(t), u(t) and H(t) of the pair.
    Time,
    /// The parameter plane (a scenario without ranges: the explanation of how to add one).
    Params,
}

/// The figures' file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// Raster, through wgpu.
    #[default]
    Png,
    /// Vector, from the same drawn shapes.
    Svg,
}

impl View {
    /// All views, in file order.
    pub const ALL: [View; 7] = [
        View::Heatmap,
        View::Phase,
        View::Decay,
        View::Conditions,
        View::Certificate,
        View::Time,
        View::Params,
    ];

    /// File stem: the tab's, except for the certificate (the heatmap with its boxes).
    pub fn name(self) -> &'static str {
        match self {
            View::Certificate => "certificate",
            other => other.tab().stem(),
        }
    }

    fn tab(self) -> Tab {
        match self {
            View::Heatmap => Tab::Heatmap,
            View::Phase => Tab::Phase,
            View::Decay => Tab::Decay,
            View::Conditions => Tab::Conditions,
            View::Certificate => Tab::Heatmap,
            View::Time => Tab::Time,
            View::Params => Tab::Params,
        }
    }
}

impl std::str::FromStr for View {
    type Err = RenderError;

    /// A view by its file stem.
    fn from_str(s: &str) -> Result<Self, RenderError> {
        View::ALL
            .into_iter()
            .find(|v| v.name() == s.trim())
            .ok_or_else(|| RenderError::UnknownView(s.trim().to_string()))
    }
}

/// Parses `heatmap,phase,decay,conditions` or `all`.
pub fn parse_views(s: &str) -> Result<Vec<View>, RenderError> {
    if s.trim() == "all" {
        return Ok(View::ALL.to_vec());
    }
    let mut out = Vec::new();
    for p in s.split(',') {
        let v: View = p.parse()?;
        if !out.contains(&v) {
            out.push(v);
        }
    }
    Ok(out)
}

/// What to render.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    /// Views to render.
    pub views: Vec<View>,
    /// Width in points.
    pub width: u32,
    /// Height in points.
    pub height: u32,
    /// Pixels per point.
    pub scale: f32,
    /// Pair start x0 (default: the scenario's first pair).
    pub x0: Option<Vec<f64>>,
    /// Pair start y0.
    pub y0: Option<Vec<f64>>,
    /// Pair final time.
    pub t_end: Option<f64>,
    /// Time budget of the certificate view's branch-and-bound (s).
    pub certify_secs: f64,
    /// PNG or SVG.
    pub format: Format,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            views: View::ALL.to_vec(),
            width: 900,
            height: 640,
            scale: 1.0,
            x0: None,
            y0: None,
            t_end: None,
            certify_secs: 2.0,
            format: Format::Png,
        }
    }
}

/// Why figures could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No wgpu adapter at all, not even a software one.
    #[error(
        "no GPU adapter could be found for headless rendering (on Debian/Ubuntu, \
         `apt-get install mesa-vulkan-drivers` provides a software Vulkan adapter, lavapipe)"
    )]
    NoAdapter(#[source] wgpu::RequestAdapterError),
    /// The adapter would not give a device.
    #[error("creating the wgpu device")]
    Device(#[source] wgpu::RequestDeviceError),
    /// The image is larger than the adapter's textures.
    #[error("{w}×{h} px exceeds this adapter's texture limit of {max}")]
    TooLarge {
        /// Width in pixels.
        w: u32,
        /// Height in pixels.
        h: u32,
        /// The adapter's largest texture side.
        max: u32,
    },
    /// The shader's uniforms (its constants and the base state) exceed the adapter's
    /// uniform buffer.
    #[error("the μ map's {bytes} bytes of uniforms exceed this adapter's limit of {max}")]
    TooManyValues {
        /// Bytes needed.
        bytes: usize,
        /// The adapter's largest uniform buffer binding.
        max: u64,
    },
    /// Waiting for the GPU failed.
    #[error("waiting for the GPU")]
    Poll(#[source] wgpu::PollError),
    /// The readback's callback never ran.
    #[error("readback was cancelled")]
    Cancelled(#[source] std::sync::mpsc::RecvError),
    /// The readback buffer could not be mapped.
    #[error("mapping the readback buffer")]
    Map(#[source] wgpu::BufferAsyncError),
    /// The mapped readback buffer could not be read.
    #[error("reading the readback buffer")]
    Mapped(#[source] wgpu::MapRangeError),
    /// The system has no GPU map (the CPU map is the one to use).
    #[error("no GPU map for this system")]
    NoGpuMap(#[source] crate::core::analysis::wgsl::ShaderError),
    /// The generated shader did not validate (a bug: the CPU map is the one to use).
    #[error("the generated μ map shader did not validate: {0}")]
    Shader(String),
    /// PNG encoding failed.
    #[error("encoding PNG: {0}")]
    Png(String),
    /// The scenario does not compile (the editor's error).
    #[error("the scenario does not compile: {0}")]
    Compile(String),
    /// The playground has no system or analysis to describe.
    #[error("the scenario was not analysed")]
    NotAnalysed,
    /// A view name that is not one of [`View::ALL`].
    #[error(
        "unknown view `{0}`; the views are heatmap, phase, decay, conditions, certificate, time, params (or all)"
    )]
    UnknownView(String),
    /// The output folder could not be created.
    #[error("creating {}", path.display())]
    CreateDir {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The manifest could not be serialized.
    #[error("serializing the manifest")]
    Json(#[source] serde_json::Error),
}
