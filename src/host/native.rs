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

    /// A known path is written at once (a folder: into it); where `CONTRACTION_LAB_SAVE_DIR`
    /// is set (automation), into that folder; otherwise the save dialog (on its own thread,
    /// its outcome through `take_saved`), and where no dialog can appear ([`dialog_possible`],
    /// or one returned before a person could have answered it) into the typed folder or the
    /// working directory, saying so.
    fn save_file(&self, file: SaveRequest) -> Result<String, String> {
        if let Some(path) = &file.path {
            return write_to(std::path::Path::new(path.trim()), &file)
                .map(|p| format!("saved {p}"));
        }
        if let Some(dir) = std::env::var_os("CONTRACTION_LAB_SAVE_DIR") {
            return write_to(std::path::Path::new(&dir), &file).map(|p| format!("saved {p}"));
        }
        if !dialog_possible(|k| std::env::var_os(k)) {
            return save_without_dialog(&file);
        }
        let name = file.name.clone();
        std::thread::spawn(move || {
            let asked = std::time::Instant::now();
            let mut dialog = rfd::FileDialog::new()
                .set_title("Save")
                .set_file_name(&file.name);
            if let Some(dir) = typed_folder(&file) {
                dialog = dialog.set_directory(dir);
            }
            let outcome = match dialog.save_file() {
                Some(path) => write_to(&path, &file),
                None if asked.elapsed().as_secs_f64() < NO_DIALOG_SECS => {
                    save_without_dialog(&file)
                }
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

/// A dialog that answers sooner than this never appeared: the portal and zenity both failed
/// (rfd says only "no file").
const NO_DIALOG_SECS: f64 = 0.3;

/// Whether a save dialog can appear: rfd asks the XDG desktop portal over the session D-Bus
/// (its address in `DBUS_SESSION_BUS_ADDRESS`, or the socket `$XDG_RUNTIME_DIR/bus`), then
/// zenity (on `PATH`).
fn dialog_possible(var: impl Fn(&str) -> Option<std::ffi::OsString>) -> bool {
    let bus = var("DBUS_SESSION_BUS_ADDRESS").is_some_and(|a| !a.is_empty())
        || var("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).join("bus").exists());
    let zenity =
        var("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("zenity").is_file()));
    bus || zenity
}

/// The folder the user typed beside Open, if it is one.
fn typed_folder(file: &SaveRequest) -> Option<std::path::PathBuf> {
    let typed = std::path::Path::new(file.folder.as_deref()?.trim());
    typed.is_dir().then(|| typed.to_path_buf())
}

/// Where no dialog can appear: into the typed folder, else the working directory.
fn save_without_dialog(file: &SaveRequest) -> Result<String, String> {
    let dir = typed_folder(file).unwrap_or_else(|| std::path::PathBuf::from("."));
    write_to(&dir, file).map(|p| {
        format!(
            "no file dialog on this desktop (no XDG desktop portal, no zenity): saved {p}; \
             type a folder in the path field to save there"
        )
    })
}

/// Writes the file at `path`, or into it under the file's name when it is a folder; the
/// absolute path written, or why not.
fn write_to(path: &std::path::Path, file: &SaveRequest) -> Result<String, String> {
    let path = if path.is_dir() {
        path.join(&file.name)
    } else {
        path.to_path_buf()
    };
    let shown = std::path::absolute(&path).unwrap_or(path.clone());
    std::fs::write(&path, &file.bytes)
        .map(|()| shown.display().to_string())
        .map_err(|e| format!("could not write {}: {e}", shown.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(
        pairs: &'a [(&'a str, &'a str)],
    ) -> impl Fn(&str) -> Option<std::ffi::OsString> + 'a {
        move |k| pairs.iter().find(|(n, _)| *n == k).map(|(_, v)| v.into())
    }

    #[test]
    fn no_dialog_is_expected_without_a_session_bus_or_zenity() {
        let empty = tempfile_dir("no-bus");
        let runtime = empty.display().to_string();
        let path = empty.display().to_string();
        assert!(!dialog_possible(env(&[
            ("XDG_RUNTIME_DIR", &runtime),
            ("PATH", &path)
        ])));
        assert!(dialog_possible(env(&[(
            "DBUS_SESSION_BUS_ADDRESS",
            "unix:path=/x"
        )])));
        std::fs::write(empty.join("zenity"), "").unwrap();
        assert!(dialog_possible(env(&[("PATH", &path)])));
        std::fs::write(empty.join("bus"), "").unwrap();
        assert!(dialog_possible(env(&[("XDG_RUNTIME_DIR", &runtime)])));
    }

    #[test]
    fn without_a_dialog_a_file_goes_into_the_typed_folder_and_says_where() {
        let dir = tempfile_dir("typed");
        let mut file = SaveRequest::new("s.toml".into(), "text/plain", b"states = []".to_vec());
        file.folder = Some(format!(" {} ", dir.display()));
        let said = save_without_dialog(&file).unwrap();
        assert!(
            said.contains("no file dialog") && said.contains("s.toml"),
            "{said}"
        );
        assert_eq!(std::fs::read(dir.join("s.toml")).unwrap(), b"states = []");
    }

    #[test]
    fn a_typed_folder_as_the_path_saves_into_it_and_a_file_path_as_itself() {
        let dir = tempfile_dir("path");
        let file = SaveRequest::new("a.svg".into(), "image/svg+xml", b"<svg/>".to_vec());
        write_to(&dir, &file).unwrap();
        assert!(dir.join("a.svg").is_file());
        write_to(&dir.join("b.toml"), &file).unwrap();
        assert!(dir.join("b.toml").is_file());
        assert!(
            write_to(&dir.join("missing/c.toml"), &file)
                .unwrap_err()
                .contains("could not write")
        );
    }

    fn tempfile_dir(tag: &str) -> std::path::PathBuf {
        let d =
            std::env::temp_dir().join(format!("contraction-lab-save-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
