//! The desktop host: threads for background work, native file dialogs (XDG portal),
//! files by path, and the window's wgpu device for the heatmap's preview of an edit.

use contraction_lab::ui::{GpuHeatmapRequest, Platform, SaveRequest};

use super::gpu_preview::GpuPreview;

/// Threads for background work, native file dialogs (XDG portal), files by path, and
/// the window's wgpu device for the heatmap's preview of an edit.
pub struct NativePlatform {
    gpu: Option<GpuPreview>,
}

impl NativePlatform {
    /// With the window's wgpu state (None: no GPU preview).
    pub fn new(state: Option<&egui_wgpu::RenderState>) -> Self {
        Self {
            gpu: state.map(GpuPreview::new),
        }
    }
}

/// A scenario file picked in the native dialog, once read.
static PICKED: std::sync::Mutex<Option<(String, String)>> = std::sync::Mutex::new(None);
static SAVED: std::sync::Mutex<Option<Result<String, String>>> = std::sync::Mutex::new(None);

impl Platform for NativePlatform {
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
        std::thread::Builder::new()
            .name("analysis".into())
            .spawn(job)
            .is_ok()
    }

    /// A known path is written at once; otherwise the save dialog (on its own thread,
    /// its outcome through `take_saved`), or, where `CONTRACTION_LAB_SAVE_DIR` is set
    /// (automation, no desktop portal), that folder.
    fn save_file(&self, file: SaveRequest) -> Result<String, String> {
        let write = |path: std::path::PathBuf, bytes: &[u8]| -> Result<String, String> {
            let shown = std::path::absolute(&path).unwrap_or(path.clone());
            std::fs::write(&path, bytes)
                .map(|()| shown.display().to_string())
                .map_err(|e| format!("could not write {}: {e}", shown.display()))
        };
        if let Some(path) = &file.path {
            return write(path.into(), &file.bytes).map(|p| format!("saved {p}"));
        }
        if let Some(dir) = std::env::var_os("CONTRACTION_LAB_SAVE_DIR") {
            let path = std::path::Path::new(&dir).join(&file.name);
            return write(path, &file.bytes).map(|p| format!("saved {p}"));
        }
        let name = file.name.clone();
        std::thread::spawn(move || {
            let outcome = match rfd::FileDialog::new()
                .set_title("Save")
                .set_file_name(&file.name)
                .save_file()
            {
                Some(path) => write(path, &file.bytes),
                None => Err(format!(
                    "{} was not saved (the dialog was closed)",
                    file.name
                )),
            };
            if let Ok(mut slot) = SAVED.lock() {
                *slot = Some(outcome);
            }
        });
        Ok(format!("saving {name}: choose where in the dialog"))
    }

    fn take_saved(&self) -> Option<Result<String, String>> {
        SAVED.lock().ok().and_then(|mut slot| slot.take())
    }

    fn read_scenario(&self, path: &str) -> Result<String, String> {
        std::fs::read_to_string(path.trim()).map_err(|e| format!("could not read {path}: {e}"))
    }

    fn pick_scenario(&self) -> bool {
        // The portal dialog blocks, so it runs off the UI thread; the playground picks the
        // file up with `take_picked` on a later frame.
        std::thread::spawn(|| {
            let Some(path) = rfd::FileDialog::new()
                .set_title("Open scenario")
                .add_filter("scenario", &["toml"])
                .pick_file()
            else {
                return;
            };
            let name = path.display().to_string();
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| format!("# could not read the file: {e}"));
            if let Ok(mut slot) = PICKED.lock() {
                *slot = Some((name, text));
            }
        });
        true
    }

    fn take_picked(&self) -> Option<(String, String)> {
        PICKED.lock().ok().and_then(|mut slot| slot.take())
    }

    fn gpu_heatmap(&self, r: &GpuHeatmapRequest<'_>) -> Option<Result<egui::TextureId, String>> {
        self.gpu.as_ref()?.draw(r)
    }

    fn gpu_name(&self) -> Option<String> {
        self.gpu.as_ref().map(GpuPreview::name)
    }
}
