//! The heatmap's preview of an edit, drawn by the GPU on the window's own wgpu device and
//! renderer: the desktop's adapter, or WebGL2 in the browser.

use std::sync::{Arc, Mutex};

use contraction_lab::render::{GpuMap, MapStyle, ScreenMap};
use contraction_lab::ui::GpuHeatmapRequest;

/// eframe's device and renderer, and the map drawn with them.
pub struct GpuPreview {
    map: Mutex<ScreenMap>,
    renderer: Arc<egui::mutex::RwLock<egui_wgpu::Renderer>>,
    name: String,
}

impl GpuPreview {
    /// On the window's wgpu state.
    pub fn new(state: &egui_wgpu::RenderState) -> Self {
        let info = state.adapter.get_info();
        let map = GpuMap::on_device(state.device.clone(), state.queue.clone(), &info);
        Self {
            name: format!("{} ({:?})", info.name, info.backend),
            map: Mutex::new(ScreenMap::new(map)),
            renderer: Arc::clone(&state.renderer),
        }
    }

    /// Draws the requested map into the kept texture (see `Platform::gpu_heatmap`).
    pub fn draw(&self, r: &GpuHeatmapRequest<'_>) -> Option<Result<egui::TextureId, String>> {
        let mut map = self.map.lock().ok()?;
        let style = MapStyle {
            closed: r.closed,
            scale: r.scale,
        };
        let mut renderer = self.renderer.write();
        Some(
            map.draw(&mut renderer, r.system, r.slice, r.nx, r.ny, style)
                .map_err(|e| super::error::chain(&e)),
        )
    }

    /// The adapter and its backend, in words.
    pub fn name(&self) -> String {
        self.name.clone()
    }
}
