//! The μ heatmap on the GPU: the fragment shader `analysis::wgsl` generates for a system,
//! drawn as one triangle over a target of the grid's size, its coloured image and (read
//! back) its maps (open, plus, minus, H). The pipeline is kept while the shader's text is
//! the same (a new system, norm or pair of axes compiles a new one; a new window, base
//! state, parameter value or colour scale does not). [`GpuMap`] reads the result back (the
//! CLI, the tests); [`ScreenMap`] leaves the image on the GPU for the app's egui renderer
//! to draw. It needs nothing beyond WebGL2: one uniform buffer and colour targets.

use wgpu::util::DeviceExt;

use crate::core::analysis::Slice;
use crate::core::analysis::wgsl::{MapShader, MapUniforms, Outputs, map_shader, map_uniforms};
use crate::core::model::system::System;

use super::RenderError;
use super::gpu::{Readback, open_device, open_webgl2_like_device};

/// How the image is coloured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapStyle {
    /// Colour the closed loop (F⁺ where H > 0, F⁻ elsewhere) instead of the open loop.
    pub closed: bool,
    /// The diverging map's scale: μ + c̄ = ±scale are the deepest blue and red.
    pub scale: f64,
}

/// What one dispatch computed: f32 maps row-major with y outer (as `analysis::Grid`), and
/// the RGBA8 image with its first row at the window's top.
#[derive(Debug, Clone, PartialEq)]
pub struct GpuMaps {
    /// Columns.
    pub nx: usize,
    /// Rows.
    pub ny: usize,
    /// μ(∂f/∂x).
    pub open: Vec<f32>,
    /// μ(∂F⁺/∂x).
    pub plus: Vec<f32>,
    /// μ(∂F⁻/∂x).
    pub minus: Vec<f32>,
    /// H.
    pub h: Vec<f32>,
    /// The shown value's colour, 4 bytes a point.
    pub rgba: Vec<u8>,
}

/// A wgpu device with the current map pipeline.
pub struct GpuMap {
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// The shader text the pipeline was built from, and the pipeline.
    pipeline: Option<(String, wgpu::RenderPipeline)>,
    /// Pipelines built so far.
    built: usize,
    /// Adapter name.
    pub adapter_name: String,
    /// Backend name.
    pub backend: String,
}

impl GpuMap {
    /// Any adapter (software ones included), as the headless renderer's.
    pub fn new() -> Result<Self, RenderError> {
        let (device, queue, info) = open_device("contraction-lab μ map")?;
        Ok(Self::on_device(device, queue, &info))
    }

    /// An OpenGL (ES) adapter held to WebGL2's limits, to check natively the path the
    /// browser takes (Mesa's llvmpipe through EGL in CI).
    pub fn webgl2_like() -> Result<Self, RenderError> {
        let (device, queue, info) = open_webgl2_like_device("contraction-lab μ map (GL)")?;
        Ok(Self::on_device(device, queue, &info))
    }

    /// How many pipelines were built (a new one per new shader text).
    pub fn pipelines_built(&self) -> usize {
        self.built
    }

    /// A map on a device someone else opened (the app's window: eframe's device).
    pub fn on_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter: &wgpu::AdapterInfo,
    ) -> Self {
        Self {
            device,
            queue,
            pipeline: None,
            built: 0,
            adapter_name: adapter.name.clone(),
            backend: format!("{:?}", adapter.backend),
        }
    }

    /// μ of the three loops and H over an nx×ny grid of `slice`, and the image, read back.
    pub fn map(
        &mut self,
        sys: &System,
        slice: &Slice,
        nx: usize,
        ny: usize,
        style: MapStyle,
    ) -> Result<GpuMaps, RenderError> {
        let image = self.target(nx, ny, COLOUR)?;
        let maps = self.target(nx, ny, MAPS)?;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("μ map"),
            });
        self.encode(sys, slice, style, &image, Some(&maps), &mut encoder)?;
        let (w, h) = (nx as u32, ny as u32);
        let colours = Readback::new(&self.device, w, h);
        colours.copy_from(&mut encoder, &image);
        let values = Readback::with_texel(&self.device, w, h, 16);
        values.copy_from(&mut encoder, &maps);
        self.queue.submit(std::iter::once(encoder.finish()));
        let rgba = colours.read(&self.device)?;
        let bits = values.read(&self.device)?;
        // The maps' texels are (open, plus, minus, H) a pixel, rows from the window's top;
        // GpuMaps has one map after another, rows from its bottom.
        let mut parts: [Vec<f32>; 4] = std::array::from_fn(|_| Vec::with_capacity(nx * ny));
        for iy in 0..ny {
            let row = &bits[(ny - 1 - iy) * nx * 16..(ny - iy) * nx * 16];
            for texel in row.chunks_exact(16) {
                for (k, part) in parts.iter_mut().enumerate() {
                    let b = &texel[4 * k..4 * k + 4];
                    part.push(f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
                }
            }
        }
        let [open, plus, minus, h] = parts;
        Ok(GpuMaps {
            nx,
            ny,
            open,
            plus,
            minus,
            h,
            rgba,
        })
    }

    /// An nx×ny target of `format` that can be drawn into, copied out and (the colour)
    /// sampled by egui.
    fn target(
        &self,
        nx: usize,
        ny: usize,
        format: wgpu::TextureFormat,
    ) -> Result<wgpu::Texture, RenderError> {
        let max = self.device.limits().max_texture_dimension_2d;
        let (w, h) = (nx as u32, ny as u32);
        if nx == 0 || ny == 0 || w > max || h > max {
            return Err(RenderError::TooLarge { w, h, max });
        }
        Ok(self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("μ map target"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        }))
    }

    /// Records the draw that fills `image` (its size is the grid's) and, if given, `maps`.
    fn encode(
        &mut self,
        sys: &System,
        slice: &Slice,
        style: MapStyle,
        image: &wgpu::Texture,
        maps: Option<&wgpu::Texture>,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<(), RenderError> {
        let (w, h) = (image.width(), image.height());
        let outputs = if maps.is_some() {
            Outputs::Maps
        } else {
            Outputs::Colour
        };
        let shader = map_shader(sys, slice, outputs).map_err(RenderError::NoGpuMap)?;
        let max = self.device.limits().max_uniform_buffer_binding_size;
        if shader.uniform_bytes() as u64 > max {
            return Err(RenderError::TooManyValues {
                bytes: shader.uniform_bytes(),
                max,
            });
        }
        let pipeline = self.pipeline(&shader)?;
        let uniforms = MapUniforms {
            nx: w,
            ny: h,
            c_bar: sys.c_bar() as f32,
            inv_scale: (1.0 / style.scale.max(1e-30)) as f32,
            closed: style.closed,
        };
        let device = &self.device;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("μ map uniforms"),
            contents: &map_uniforms(&shader, uniforms, slice),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("μ map"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let views: Vec<wgpu::TextureView> = std::iter::once(image)
            .chain(maps)
            .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()))
            .collect();
        let attachments: Vec<_> = views
            .iter()
            .map(|view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            })
            .collect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("μ map"),
            color_attachments: &attachments,
            ..Default::default()
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.draw(0..3, 0..1);
        Ok(())
    }

    /// The pipeline for `shader`: the kept one if its text is the same, else a new one (its
    /// validation errors returned, not raised).
    fn pipeline(&mut self, shader: &MapShader) -> Result<wgpu::RenderPipeline, RenderError> {
        let source = &shader.source;
        if let Some((text, p)) = &self.pipeline
            && text == source
        {
            return Ok(p.clone());
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("μ map"),
                source: wgpu::ShaderSource::Wgsl(source.as_str().into()),
            });
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        let targets = match shader.outputs {
            Outputs::Colour => vec![target(COLOUR)],
            Outputs::Maps => vec![target(COLOUR), target(MAPS)],
        };
        let pipeline = self
            .device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("μ map"),
                layout: None,
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            });
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Shader(e.to_string()));
        }
        self.built += 1;
        self.pipeline = Some((source.to_owned(), pipeline.clone()));
        Ok(pipeline)
    }
}

/// The colour target: the sRGB bytes in a plain 8-bit format, as egui's own textures (egui's
/// shader decodes them; an `-srgb` format would decode them twice and darken the map).
const COLOUR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The maps' target: the f32 bits of (open, plus, minus, H), a format WebGL2 can draw into
/// without extensions.
const MAPS: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;

/// The heatmap drawn by the GPU into a texture the app's egui renderer samples directly (no
/// readback): the desktop's preview of an edit while a slider is dragged.
pub struct ScreenMap {
    map: GpuMap,
    /// The kept image and its egui id (a new one only when the grid's size changes).
    target: Option<(wgpu::Texture, egui::TextureId)>,
}

impl ScreenMap {
    /// On the app's device.
    pub fn new(map: GpuMap) -> Self {
        Self { map, target: None }
    }

    /// Computes the map of `sys` over `slice` into the kept image and returns its id in
    /// `renderer` (submitted before the frame's own drawing, so the frame shows it).
    pub fn draw(
        &mut self,
        renderer: &mut egui_wgpu::Renderer,
        sys: &System,
        slice: &Slice,
        nx: usize,
        ny: usize,
        style: MapStyle,
    ) -> Result<egui::TextureId, RenderError> {
        let same = |t: &wgpu::Texture| t.width() as usize == nx && t.height() as usize == ny;
        if !self.target.as_ref().is_some_and(|(t, _)| same(t)) {
            let image = self.map.target(nx, ny, COLOUR)?;
            let view = image.create_view(&wgpu::TextureViewDescriptor::default());
            let id = match self.target.take() {
                Some((_, id)) => {
                    renderer.update_egui_texture_from_wgpu_texture(
                        &self.map.device,
                        &view,
                        wgpu::FilterMode::Nearest,
                        id,
                    );
                    id
                }
                None => renderer.register_native_texture(
                    &self.map.device,
                    &view,
                    wgpu::FilterMode::Nearest,
                ),
            };
            self.target = Some((image, id));
        }
        let Some((image, id)) = &self.target else {
            unreachable!("the target was just made");
        };
        let mut encoder = self
            .map
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("μ map on screen"),
            });
        self.map
            .encode(sys, slice, style, image, None, &mut encoder)?;
        self.map.queue.submit(std::iter::once(encoder.finish()));
        Ok(*id)
    }
}
