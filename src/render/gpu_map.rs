//! The μ heatmap on the GPU: the shader `analysis::wgsl` generates for a system, run as one
//! compute dispatch over the grid, its maps (open, plus, minus, H) and its coloured image
//! read back. The pipeline is kept while the shader's text is the same (a new system, norm
//! or pair of axes compiles a new one; a new window, base state, parameter value or colour
//! scale does not). [`GpuMap`] reads the result back (the CLI, the tests); [`ScreenMap`]
//! leaves the image on the GPU for the app's egui renderer to draw.

use wgpu::util::DeviceExt;

use crate::core::analysis::Slice;
use crate::core::analysis::wgsl::{MapUniforms, WORKGROUP, map_inputs, map_shader};
use crate::core::model::system::System;

use super::RenderError;
use super::gpu::{Readback, open_device, read_buffer};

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
    pipeline: Option<(String, wgpu::ComputePipeline)>,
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
        Ok(Self {
            device,
            queue,
            pipeline: None,
            built: 0,
            adapter_name: info.name,
            backend: format!("{:?}", info.backend),
        })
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
        let image = self.image(nx, ny)?;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("μ map"),
            });
        let maps = self.encode(sys, slice, style, &image, &mut encoder)?;
        let size = nx * ny;
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("μ maps readback"),
            size: maps.size(),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_buffer_to_buffer(&maps, 0, &staging, 0, maps.size());
        let readback = Readback::new(&self.device, nx as u32, ny as u32);
        readback.copy_from(&mut encoder, &image);
        self.queue.submit(std::iter::once(encoder.finish()));
        let rgba = readback.read(&self.device)?;
        let values = read_f32(&self.device, &staging)?;
        let part = |k: usize| values[k * size..(k + 1) * size].to_vec();
        Ok(GpuMaps {
            nx,
            ny,
            open: part(0),
            plus: part(1),
            minus: part(2),
            h: part(3),
            rgba,
        })
    }

    /// An nx×ny image the shader can write (`Rgba8Unorm`) and egui can sample as sRGB (the
    /// bytes are sRGB-encoded, as egui's own textures).
    fn image(&self, nx: usize, ny: usize) -> Result<wgpu::Texture, RenderError> {
        let limits = self.device.limits();
        let max = limits.max_texture_dimension_2d;
        let (w, h) = (nx as u32, ny as u32);
        let map_bytes = (4 * nx * ny * 4) as u64;
        if nx == 0
            || ny == 0
            || w > max
            || h > max
            || map_bytes > limits.max_storage_buffer_binding_size
        {
            return Err(RenderError::TooLarge { w, h, max });
        }
        Ok(self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("μ map image"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[wgpu::TextureFormat::Rgba8UnormSrgb],
        }))
    }

    /// Records the dispatch that fills `image` (its size is the grid's) and returns the
    /// buffer of the maps it writes.
    fn encode(
        &mut self,
        sys: &System,
        slice: &Slice,
        style: MapStyle,
        image: &wgpu::Texture,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<wgpu::Buffer, RenderError> {
        let (w, h) = (image.width(), image.height());
        let (nx, ny) = (w as usize, h as usize);
        let shader = map_shader(sys, slice).map_err(RenderError::NoGpuMap)?;
        let pipeline = self.pipeline(&shader.source)?;
        let uniforms = MapUniforms {
            nx: w,
            ny: h,
            c_bar: sys.c_bar as f32,
            inv_scale: (1.0 / style.scale.max(1e-30)) as f32,
            closed: style.closed,
        };
        let device = &self.device;
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("μ map uniforms"),
            contents: &uniforms.to_bytes(),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let inputs: Vec<u8> = map_inputs(&shader, slice, nx, ny)
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let inputs = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("μ map inputs"),
            contents: &inputs,
            usage: wgpu::BufferUsages::STORAGE,
        });
        let maps = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("μ maps"),
            size: (4 * nx * ny * 4) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let view = image.create_view(&wgpu::TextureViewDescriptor::default());
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("μ map"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                entry(0, uniform.as_entire_binding()),
                entry(1, inputs.as_entire_binding()),
                entry(2, maps.as_entire_binding()),
                entry(3, wgpu::BindingResource::TextureView(&view)),
            ],
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("μ map"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(w.div_ceil(WORKGROUP), h.div_ceil(WORKGROUP), 1);
        drop(pass);
        Ok(maps)
    }

    /// The pipeline for `source`: the kept one if the text is the same, else a new one (its
    /// validation errors returned, not raised).
    fn pipeline(&mut self, source: &str) -> Result<wgpu::ComputePipeline, RenderError> {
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
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("μ map"),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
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

fn entry(binding: u32, resource: wgpu::BindingResource<'_>) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource }
}

/// The f32 values in the (MAP_READ) buffer, once the submitted copy into it is done.
fn read_f32(device: &wgpu::Device, staging: &wgpu::Buffer) -> Result<Vec<f32>, RenderError> {
    let bytes = read_buffer(device, staging)?;
    Ok(bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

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
            let image = self.map.image(nx, ny)?;
            let view = srgb_view(&image);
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
        self.map.encode(sys, slice, style, image, &mut encoder)?;
        self.map.queue.submit(std::iter::once(encoder.finish()));
        Ok(*id)
    }
}

/// The image viewed as sRGB for sampling.
fn srgb_view(image: &wgpu::Texture) -> wgpu::TextureView {
    image.create_view(&wgpu::TextureViewDescriptor {
        format: Some(wgpu::TextureFormat::Rgba8UnormSrgb),
        ..Default::default()
    })
}
