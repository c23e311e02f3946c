//! Headless rendering: the same egui views as the app, drawn through egui-wgpu into an
//! offscreen texture and written as PNG, with no window and no display server. Runs on any
//! wgpu adapter, including lavapipe (Debian `mesa-vulkan-drivers`) on a CPU-only machine.

use std::path::Path;

use anyhow::{Context, anyhow, bail};
use serde::Serialize;

use crate::core::analysis::lerp;
use crate::core::model::scenario::Scenario;
use crate::ui::export::Figure;
use crate::ui::{Playground, Synchronous, Tab};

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
    pub const ALL: [View; 6] = [
        View::Heatmap,
        View::Phase,
        View::Decay,
        View::Conditions,
        View::Certificate,
        View::Time,
    ];

    /// File stem.
    pub fn name(self) -> &'static str {
        match self {
            View::Heatmap => "heatmap",
            View::Phase => "phase",
            View::Decay => "decay",
            View::Conditions => "conditions",
            View::Certificate => "certificate",
            View::Time => "time",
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
        }
    }
}

/// Parses `heatmap,phase,decay,conditions` or `all`.
pub fn parse_views(s: &str) -> anyhow::Result<Vec<View>> {
    if s.trim() == "all" {
        return Ok(View::ALL.to_vec());
    }
    let mut out = Vec::new();
    for p in s.split(',') {
        let v = View::ALL
            .into_iter()
            .find(|v| v.name() == p.trim())
            .ok_or_else(|| {
                anyhow!(
                    "unknown view `{}`; the views are heatmap, phase, decay, conditions, certificate, time (or all)",
                    p.trim()
                )
            })?;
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

/// The manifest written next to the figures.
#[derive(Debug, Clone, Serialize)]
pub struct Manifest {
    /// Scenario name.
    pub scenario: String,
    /// Norm.
    pub norm: String,
    /// c_bar.
    pub c_bar: f64,
    /// The conditions report.
    pub conditions: crate::core::analysis::ConditionsReport,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// wgpu backend.
    pub backend: String,
    /// Adapter name.
    pub adapter: String,
    /// Image size in pixels.
    pub size_px: [u32; 2],
    /// The interval certificate, when the certificate view was rendered.
    pub certificate: Option<serde_json::Value>,
}

/// An offscreen wgpu device with an egui renderer.
pub struct Headless {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: egui_wgpu::Renderer,
    /// Adapter name.
    pub adapter_name: String,
    /// Backend name.
    pub backend: String,
}

const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

impl Headless {
    /// Finds an adapter (any backend, software ones included) and sets up the renderer.
    pub fn new() -> anyhow::Result<Self> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .or_else(|_| {
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                force_fallback_adapter: true,
                ..Default::default()
            }))
        })
        .map_err(|e| {
            anyhow!(
                "no GPU adapter could be found for headless rendering ({e}). On Debian/Ubuntu, \
                 `apt-get install mesa-vulkan-drivers` provides a software Vulkan adapter (lavapipe)"
            )
        })?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("contraction-lab headless"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .context("creating the wgpu device")?;
        let renderer =
            egui_wgpu::Renderer::new(&device, FORMAT, egui_wgpu::RendererOptions::PREDICTABLE);
        Ok(Self {
            device,
            queue,
            renderer,
            adapter_name: info.name,
            backend: format!("{:?}", info.backend),
        })
    }

    /// Draws a figure through egui-wgpu and returns RGBA8 pixels (sRGB) with their size.
    pub fn rasterize(&mut self, fig: &Figure) -> anyhow::Result<(Vec<u8>, [u32; 2])> {
        for (id, delta) in &fig.deltas {
            self.renderer
                .update_texture(&self.device, &self.queue, *id, delta);
        }
        let ppp = fig.pixels_per_point;
        let prims = fig.ctx.tessellate(fig.shapes.clone(), ppp);
        let [w, h] = fig.size_px();
        let max = self.device.limits().max_texture_dimension_2d;
        if w > max || h > max {
            bail!("{w}×{h} px exceeds this adapter's texture limit of {max}");
        }
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("figure"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let screen_desc = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: ppp,
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("figure"),
            });
        let extra = self.renderer.update_buffers(
            &self.device,
            &self.queue,
            &mut encoder,
            &prims,
            &screen_desc,
        );
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.renderer.render(&mut pass, &prims, &screen_desc);
        }
        let padded = (w * 4).div_ceil(256) * 256;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (padded * h) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue
            .submit(extra.into_iter().chain(std::iter::once(encoder.finish())));
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| anyhow!("waiting for the GPU: {e}"))?;
        rx.recv()
            .map_err(|_| anyhow!("readback was cancelled"))?
            .map_err(|e| anyhow!("mapping the readback buffer: {e}"))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| anyhow!("reading the readback buffer: {e:?}"))?;
        let mut rgba = Vec::with_capacity((w * h * 4) as usize);
        for row in 0..h as usize {
            let start = row * padded as usize;
            rgba.extend_from_slice(&data[start..start + (w * 4) as usize]);
        }
        drop(data);
        buffer.unmap();
        // Free what this figure uploaded.
        let ids: std::collections::BTreeSet<_> = fig.deltas.iter().map(|(id, _)| *id).collect();
        for id in ids {
            self.renderer.free_texture(&id);
        }
        Ok((rgba, [w, h]))
    }
}

/// Encodes RGBA8 pixels as PNG.
pub fn encode_png(rgba: &[u8], size: [u32; 2]) -> anyhow::Result<Vec<u8>> {
    crate::ui::export::encode_png(rgba, size).map_err(|e| anyhow!("encoding PNG: {e}"))
}

/// Renders a scenario's views into `out` with a fresh adapter.
pub fn render_scenario(
    sc: &Scenario,
    out: &Path,
    opts: &RenderOptions,
) -> anyhow::Result<Manifest> {
    let mut h = Headless::new()?;
    render_with(&mut h, sc, out, opts)
}

/// Renders with an existing adapter (the `figures` command reuses one for all scenarios).
pub fn render_with(
    h: &mut Headless,
    sc: &Scenario,
    out: &Path,
    opts: &RenderOptions,
) -> anyhow::Result<Manifest> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut pg = Playground::with_scenario(sc);
    if pg.model.system.is_none() {
        bail!("the scenario does not compile: {:?}", pg.editor.error);
    }
    if let Some(t) = opts.t_end {
        pg.pair_t_end = t;
    }
    let first = sc.pairs.first();
    let x0 = opts.x0.clone().or_else(|| first.map(|p| p.x0.clone()));
    let y0 = opts.y0.clone().or_else(|| first.map(|p| p.y0.clone()));
    if let (Some(x0), Some(y0)) = (&x0, &y0) {
        pg.keep_only_pair(x0, y0);
    }
    let platform = Synchronous;
    pg.poll(&platform);
    let mut files = Vec::new();
    let timing = std::env::var_os("CONTRACTION_LAB_TIMING").is_some();
    let mut clock = web_time::Instant::now();
    let mut lap = |what: &str| {
        if timing {
            eprintln!("  {what}: {:.0} ms", clock.elapsed().as_secs_f64() * 1e3);
        }
        clock = web_time::Instant::now();
    };
    lap("setup (compile, analysis, pair)");
    // The certificate view comes last, so the plain heatmap is drawn without boxes.
    let mut views = opts.views.clone();
    views.sort_by_key(|v| *v == View::Certificate);
    for &view in &views {
        if view == View::Certificate && pg.model.design.certificate.is_none() {
            pg.design.time_limit_secs = opts.certify_secs;
            pg.design_action(crate::ui::views::design::DesignAction::Certify, &platform);
            while pg.model.design.certifier.is_some() {
                pg.poll(&platform);
            }
            lap("certificate");
        }
        // Every figure is drawn in a fresh egui context, as the app's Export does.
        pg.poll(&platform);
        let size = egui::vec2(opts.width as f32, opts.height as f32);
        let fig = match view {
            View::Certificate => pg.figure_titled(
                view.tab(),
                "interval certificate on C_d: green certified, amber undecided, purple failing",
                size,
                opts.scale,
            ),
            _ => pg.figure(view.tab(), size, opts.scale),
        };
        let (file, bytes) = match opts.format {
            Format::Png => {
                let (rgba, size) = h.rasterize(&fig)?;
                (format!("{}.png", view.name()), encode_png(&rgba, size)?)
            }
            Format::Svg => (format!("{}.svg", view.name()), fig.to_svg().into_bytes()),
        };
        std::fs::write(out.join(&file), bytes).with_context(|| format!("writing {file}"))?;
        files.push(file);
        lap(&format!("{} figure", view.name()));
        let csv = format!("{}.csv", view.name());
        std::fs::write(out.join(&csv), view_data_csv(&pg, view))
            .with_context(|| format!("writing {csv}"))?;
        files.push(csv);
        lap(&format!("{} csv", view.name()));
    }
    let sys = pg
        .model
        .system
        .clone()
        .ok_or_else(|| anyhow!("no system"))?;
    let an = pg
        .model
        .analysis
        .clone()
        .ok_or_else(|| anyhow!("no analysis"))?;
    let manifest = Manifest {
        scenario: sc.name.clone(),
        norm: sys.norm.kind.as_str().into(),
        c_bar: sys.c_bar,
        conditions: an.conditions.clone(),
        files: {
            let mut f = files.clone();
            f.push("manifest.json".into());
            f
        },
        backend: h.backend.clone(),
        adapter: h.adapter_name.clone(),
        size_px: [
            (opts.width as f32 * opts.scale).round() as u32,
            (opts.height as f32 * opts.scale).round() as u32,
        ],
        certificate: pg.model.design.certificate.as_ref().map(|c| {
            serde_json::json!({
                "verdict": c.verdict.as_str(),
                "counterexample": c.counterexample.as_ref().map(|x| x.x.clone()),
                "boxes": {"certified": c.certified, "undecided": c.undecided,
                          "counterexample": c.counterexample_boxes},
                "rate": c.rate,
                "certified_fraction": c.certified_fraction,
                "elapsed_secs": c.elapsed_secs,
            })
        }),
    };
    std::fs::write(
        out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)?,
    )
    .context("writing manifest.json")?;
    Ok(manifest)
}

/// The data behind a view, as CSV.
pub fn view_data_csv(pg: &Playground, view: View) -> String {
    let mut s = String::new();
    let Some(an) = &pg.model.analysis else {
        return s;
    };
    let names = pg
        .model
        .system
        .as_ref()
        .map(|s| s.scenario.states.clone())
        .unwrap_or_default();
    match view {
        View::Heatmap => {
            let g = &an.mu_open;
            s.reserve(g.values.len() * 64);
            s.push_str(&format!(
                "{},{},mu_open,mu_plus,mu_minus,H\n",
                names[an.slice.ax], names[an.slice.ay]
            ));
            let mut buf = ryu::Buffer::new();
            let mut num = |s: &mut String, v: f64| {
                if v.is_finite() {
                    s.push_str(buf.format_finite(v));
                } else {
                    s.push_str(if v.is_nan() {
                        "NaN"
                    } else if v > 0.0 {
                        "inf"
                    } else {
                        "-inf"
                    });
                }
            };
            for iy in 0..g.ny {
                let y = lerp(an.slice.y, iy, g.ny);
                for ix in 0..g.nx {
                    let k = iy * g.nx + ix;
                    num(&mut s, lerp(an.slice.x, ix, g.nx));
                    for v in [
                        y,
                        g.values[k],
                        an.mu_plus.values[k],
                        an.mu_minus.values[k],
                        an.h.values[k],
                    ] {
                        s.push(',');
                        num(&mut s, v);
                    }
                    s.push('\n');
                }
            }
        }
        View::Certificate => {
            if let Some(c) = &pg.model.design.certificate {
                let lo: Vec<String> = names.iter().map(|n| format!("{n}_lo")).collect();
                let hi: Vec<String> = names.iter().map(|n| format!("{n}_hi")).collect();
                s.push_str(&format!(
                    "{},{},verdict,depth\n",
                    lo.join(","),
                    hi.join(",")
                ));
                for b in &c.boxes {
                    let v: Vec<String> = b.lo.iter().chain(&b.hi).map(|v| v.to_string()).collect();
                    s.push_str(&format!(
                        "{},{},{}\n",
                        v.join(","),
                        b.verdict.as_str(),
                        b.depth
                    ));
                }
            }
        }
        View::Phase | View::Time => {
            if let Some(p) = pg.model.pair() {
                s = crate::ui::views::pairs::trajectory_csv(p);
            }
        }
        View::Decay => {
            if let Some(p) = pg.model.pair() {
                let (d, b) = &p.closed;
                s.push_str("t,distance_switched,bound,distance_open_loop\n");
                let d0 = d.value.first().copied().unwrap_or(0.0);
                for i in 0..d.t.len() {
                    let open = p
                        .open
                        .as_ref()
                        .and_then(|(_, _, o)| o.value.get(i))
                        .map_or(String::new(), |v| v.to_string());
                    s.push_str(&format!(
                        "{},{},{},{}\n",
                        d.t[i],
                        d.value[i],
                        b.k * d0 * (-b.c * d.t[i]).exp(),
                        open
                    ));
                }
            }
        }
        View::Conditions => {
            s.push_str("id,holds,worst,limit,points,undefined,at\n");
            for c in &an.conditions.conditions {
                let at = c.at.as_ref().map_or(String::new(), |a| {
                    a.iter()
                        .map(|v| v.to_string())
                        .collect::<Vec<_>>()
                        .join(" ")
                });
                s.push_str(&format!(
                    "{},{},{},{},{},{},{}\n",
                    c.id,
                    c.holds,
                    c.worst.map_or(String::new(), |w| w.to_string()),
                    c.limit,
                    c.points,
                    c.undefined,
                    at
                ));
            }
        }
    }
    s
}
