//! The offscreen wgpu device: a figure's textures uploaded, its meshes drawn by egui-wgpu
//! into a texture, the pixels read back.

use crate::ui::figure::Figure;

use super::RenderError;

/// The colour target: sRGB, as egui-wgpu expects on screen.
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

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

/// Any adapter: a high-performance one if there is one, else the fallback (software) one.
fn request_adapter(instance: &wgpu::Instance) -> Result<wgpu::Adapter, RenderError> {
    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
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
    .map_err(RenderError::NoAdapter)
}

/// A device and queue on any adapter (see [`request_adapter`]), and the adapter's info.
pub(super) fn open_device(
    label: &str,
) -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), RenderError> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = request_adapter(&instance)?;
    let limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
    device_on(&adapter, label, limits)
}

/// A device on an OpenGL (ES) adapter held to WebGL2's limits: what the browser's wgpu gets
/// where there is no WebGPU, for checking natively what runs there.
pub(super) fn open_webgl2_like_device(
    label: &str,
) -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), RenderError> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::GL,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .map_err(RenderError::NoAdapter)?;
    let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
    device_on(&adapter, label, limits)
}

fn device_on(
    adapter: &wgpu::Adapter,
    label: &str,
    limits: wgpu::Limits,
) -> Result<(wgpu::Device, wgpu::Queue, wgpu::AdapterInfo), RenderError> {
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some(label),
        required_limits: limits,
        ..Default::default()
    }))
    .map_err(RenderError::Device)?;
    Ok((device, queue, adapter.get_info()))
}

impl Headless {
    /// Finds an adapter (any backend, software ones included) and sets up the renderer.
    pub fn new() -> Result<Self, RenderError> {
        let (device, queue, info) = open_device("contraction-lab headless")?;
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
    pub fn rasterize(&mut self, fig: &Figure) -> Result<(Vec<u8>, [u32; 2]), RenderError> {
        let [w, h] = fig.size_px();
        let max = self.device.limits().max_texture_dimension_2d;
        if w > max || h > max {
            return Err(RenderError::TooLarge { w, h, max });
        }
        for (id, delta) in &fig.deltas {
            self.renderer
                .update_texture(&self.device, &self.queue, *id, delta);
        }
        let ppp = fig.pixels_per_point;
        let prims = fig.ctx.tessellate(fig.shapes.clone(), ppp);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [w, h],
            pixels_per_point: ppp,
        };
        let texture = self.target(w, h);
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("figure"),
            });
        let extra =
            self.renderer
                .update_buffers(&self.device, &self.queue, &mut encoder, &prims, &screen);
        self.draw(&mut encoder, &texture, &prims, &screen);
        let readback = Readback::new(&self.device, w, h);
        readback.copy_from(&mut encoder, &texture);
        self.queue
            .submit(extra.into_iter().chain(std::iter::once(encoder.finish())));
        let rgba = readback.read(&self.device)?;
        self.free_textures(fig);
        Ok((rgba, [w, h]))
    }

    /// A `w`×`h` texture to draw into and copy from.
    fn target(&self, w: u32, h: u32) -> wgpu::Texture {
        self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("figure"),
            size: extent(w, h),
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        })
    }

    /// The egui render pass: clears to white and draws the primitives.
    fn draw(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        prims: &[egui::ClippedPrimitive],
        screen: &egui_wgpu::ScreenDescriptor,
    ) {
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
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
        self.renderer.render(&mut pass, prims, screen);
    }

    /// Frees what a figure uploaded.
    fn free_textures(&mut self, fig: &Figure) {
        let ids: std::collections::BTreeSet<_> = fig.deltas.iter().map(|(id, _)| *id).collect();
        for id in ids {
            self.renderer.free_texture(&id);
        }
    }
}

fn extent(width: u32, height: u32) -> wgpu::Extent3d {
    wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    }
}

/// A buffer the drawn texture is copied into, rows padded to wgpu's 256-byte alignment.
pub(super) struct Readback {
    buffer: wgpu::Buffer,
    /// Bytes per padded row.
    padded: u32,
    /// Bytes per texel.
    texel: u32,
    w: u32,
    h: u32,
}

impl Readback {
    /// For a w×h texture of 4-byte texels (RGBA8).
    pub(super) fn new(device: &wgpu::Device, w: u32, h: u32) -> Self {
        Self::with_texel(device, w, h, 4)
    }

    /// For a w×h texture of `texel`-byte texels.
    pub(super) fn with_texel(device: &wgpu::Device, w: u32, h: u32, texel: u32) -> Self {
        let padded = (w * texel).div_ceil(256) * 256;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: (padded * h) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Self {
            buffer,
            padded,
            texel,
            w,
            h,
        }
    }

    /// Records the copy of `texture` into the buffer.
    pub(super) fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded),
                    rows_per_image: Some(self.h),
                },
            },
            extent(self.w, self.h),
        );
    }

    /// Waits for the submitted copy and returns the pixels without the row padding.
    pub(super) fn read(self, device: &wgpu::Device) -> Result<Vec<u8>, RenderError> {
        let data = read_buffer(device, &self.buffer)?;
        let row_bytes = (self.w * self.texel) as usize;
        let mut rgba = Vec::with_capacity(row_bytes * self.h as usize);
        for row in data.chunks(self.padded as usize).take(self.h as usize) {
            rgba.extend_from_slice(&row[..row_bytes]);
        }
        Ok(rgba)
    }
}

/// Waits for the submitted copies into `buffer` (MAP_READ) and returns its bytes.
pub(super) fn read_buffer(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
) -> Result<Vec<u8>, RenderError> {
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(RenderError::Poll)?;
    rx.recv()
        .map_err(RenderError::Cancelled)?
        .map_err(RenderError::Map)?;
    let bytes = slice
        .get_mapped_range()
        .map_err(RenderError::Mapped)?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}
