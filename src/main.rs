//! The binary: the desktop app, the CLI and the web entry point. This is the only file
//! that knows which platform it runs on.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    use clap::Parser;
    let cli = contraction_lab::cli::Cli::parse();
    if cli.command.is_some() {
        return contraction_lab::cli::main_with_args(cli);
    }
    env_logger::init();
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 860.0])
            .with_title("contraction-lab"),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    let result = eframe::run_native(
        "contraction-lab",
        options,
        Box::new(|cc| {
            let platform = native::NativePlatform::new(cc.wgpu_render_state.as_ref());
            Ok(Box::new(contraction_lab::ui::app::App::new(
                cc,
                Box::new(platform),
                None,
            )))
        }),
    );
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("contraction-lab: error: could not open the window: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

/// The heatmap's preview of an edit, drawn by the GPU on the window's own wgpu device and
/// renderer: the desktop's adapter, or WebGL2 in the browser.
mod gpu_preview {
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
                    .map_err(|e| contraction_lab::cli::CliError::from(e).chain()),
            )
        }

        /// The adapter and its backend, in words.
        pub fn name(&self) -> String {
            self.name.clone()
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use contraction_lab::ui::{GpuHeatmapRequest, Platform, SaveRequest};

    use crate::gpu_preview::GpuPreview;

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

        fn gpu_heatmap(
            &self,
            r: &GpuHeatmapRequest<'_>,
        ) -> Option<Result<egui::TextureId, String>> {
            self.gpu.as_ref()?.draw(r)
        }

        fn gpu_name(&self) -> Option<String> {
            self.gpu.as_ref().map(GpuPreview::name)
        }
    }
}

#[cfg(target_arch = "wasm32")]
mod web_workers;

#[cfg(target_arch = "wasm32")]
fn main() {
    use eframe::wasm_bindgen::JsCast as _;
    eframe::WebLogger::init(log::LevelFilter::Warn).ok();
    web::show_panics();
    wasm_bindgen_futures::spawn_local(async {
        let Some(document) = web_sys::window().and_then(|w| w.document()) else {
            return;
        };
        let Some(canvas) = document
            .get_element_by_id("the_canvas_id")
            .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        else {
            log::error!("no canvas with id the_canvas_id");
            return;
        };
        web_workers::start();
        let initial = web::scenario_from_url();
        let start = eframe::WebRunner::new()
            .start(
                canvas,
                eframe::WebOptions {
                    dithering: false,
                    ..Default::default()
                },
                Box::new(move |cc| {
                    web_workers::wake_on_reply(cc.egui_ctx.clone());
                    Ok(Box::new(contraction_lab::ui::app::App::new(
                        cc,
                        Box::new(web::WebPlatform::new(cc.wgpu_render_state.as_ref())),
                        initial,
                    )))
                }),
            )
            .await;
        if let Some(loading) = document.get_element_by_id("loading") {
            match start {
                Ok(()) => loading.remove(),
                Err(e) => loading
                    .set_inner_html(&format!("<p>contraction-lab could not start: {e:?}</p>")),
            }
        }
    });
}

#[cfg(target_arch = "wasm32")]
mod web {
    use contraction_lab::ui::{
        GpuHeatmapRequest, Platform, SaveRequest, decode_scenario, encode_scenario,
    };
    use eframe::wasm_bindgen::JsCast as _;

    use crate::gpu_preview::GpuPreview;

    /// No threads: the analysis goes to the web workers ([`crate::web_workers`]) once they
    /// have started, other jobs advance a slice per frame. Links in the URL hash, files as
    /// downloads; the heatmap's preview of an edit on the page's WebGL2 (or WebGPU) device.
    pub struct WebPlatform {
        gpu: Option<GpuPreview>,
    }

    impl WebPlatform {
        /// With the canvas's wgpu state (None: no GPU preview).
        pub fn new(state: Option<&egui_wgpu::RenderState>) -> Self {
            Self {
                gpu: state.map(GpuPreview::new),
            }
        }
    }

    /// A panic anywhere shows its message over the canvas with a reload button (and in the
    /// console, and as `data-panic` on `<body>`), instead of a frozen page.
    pub fn show_panics() {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            previous(info);
            let message = info.to_string();
            let Some(document) = web_sys::window().and_then(|w| w.document()) else {
                return;
            };
            if let Some(body) = document.body() {
                let _ = body.set_attribute("data-panic", &message);
                if let Ok(div) = document.create_element("div") {
                    div.set_id("panic");
                    let escaped = message
                        .replace('&', "&amp;")
                        .replace('<', "&lt;")
                        .replace('>', "&gt;");
                    div.set_inner_html(&format!(
                        "<p><strong>contraction-lab stopped with an internal error.</strong> The page cannot continue; reload it to start again (your last saved session is kept).</p><pre>{escaped}</pre><button onclick=\"location.reload()\">Reload</button>"
                    ));
                    let _ = body.append_child(&div);
                }
            }
        }));
    }

    /// The scenario a URL hash names: `#scenario=…` (a shared link) or `#preset=STEM` (a
    /// shipped scenario), as (name, TOML text).
    fn scenario_text_from_hash(hash: &str) -> Option<(String, String)> {
        if let Some(stem) = hash.strip_prefix("#preset=") {
            return contraction_lab::core::model::reference::SHIPPED
                .iter()
                .find(|(s, _)| *s == stem)
                .map(|(s, t)| (format!("preset {s}"), (*t).to_string()));
        }
        let text = decode_scenario(hash.strip_prefix("#scenario=")?)?;
        Some(("the shared link".into(), text))
    }

    thread_local! {
        /// The URL hash last seen, to open a scenario when it changes.
        static LAST_HASH: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
    }

    /// A scenario named by a hash that changed since the last call (the first call only
    /// records the hash: the page opened with it already).
    fn scenario_from_hash_change() -> Option<(String, String)> {
        let hash = web_sys::window()?.location().hash().ok()?;
        let changed = LAST_HASH.with(|h| {
            let mut h = h.borrow_mut();
            let first = h.is_none();
            let changed = h.as_deref() != Some(hash.as_str());
            *h = Some(hash.clone());
            changed && !first
        });
        if changed {
            scenario_text_from_hash(&hash)
        } else {
            None
        }
    }

    /// The scenario text in `#scenario=…` or `#preset=…`, if any, valid or not: a broken
    /// link opens Example 1 with the link's error (`Playground::from_link`).
    pub fn scenario_from_url() -> Option<String> {
        let hash = web_sys::window()?.location().hash().ok()?;
        LAST_HASH.with(|h| *h.borrow_mut() = Some(hash.clone()));
        let (_, text) = scenario_text_from_hash(&hash)?;
        Some(text)
    }

    fn download(name: &str, mime: &str, data_url_body: &str) -> Result<String, String> {
        let document = web_sys::window()
            .and_then(|w| w.document())
            .ok_or("no document")?;
        let a = document
            .create_element("a")
            .map_err(|_| "cannot create a link")?
            .dyn_into::<web_sys::HtmlAnchorElement>()
            .map_err(|_| "not an anchor")?;
        a.set_href(&format!("data:{mime},{data_url_body}"));
        a.set_download(name);
        a.click();
        Ok(format!("{name} (download)"))
    }

    impl Platform for WebPlatform {
        fn auto_save_interval(&self) -> std::time::Duration {
            std::time::Duration::from_secs(1)
        }

        fn gpu_heatmap(
            &self,
            r: &GpuHeatmapRequest<'_>,
        ) -> Option<Result<egui::TextureId, String>> {
            self.gpu.as_ref()?.draw(r)
        }

        fn gpu_name(&self) -> Option<String> {
            self.gpu.as_ref().map(GpuPreview::name)
        }

        fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
            false
        }

        fn workers(&self) -> usize {
            crate::web_workers::workers()
        }

        fn wakes_on_reply(&self) -> bool {
            crate::web_workers::workers() > 0
        }

        fn post(
            &self,
            request: &contraction_lab::jobs::Request,
        ) -> Option<Box<dyn contraction_lab::jobs::Reply>> {
            crate::web_workers::post(request)
        }

        fn share(&self, scenario_toml: &str) -> Option<String> {
            let location = web_sys::window()?.location();
            location
                .set_hash(&format!("scenario={}", encode_scenario(scenario_toml)))
                .ok()?;
            // The hash now names what is on screen: not a change to open.
            let hash = location.hash().ok();
            LAST_HASH.with(|h| *h.borrow_mut() = hash);
            location.href().ok()
        }

        fn show_title(&self, title: &str) {
            if let Some(d) = web_sys::window().and_then(|w| w.document()) {
                d.set_title(title);
            }
        }

        fn report(&self, key: &str, value: &str) {
            if let Some(body) = web_sys::window()
                .and_then(|w| w.document())
                .and_then(|d| d.body())
            {
                let _ = body.set_attribute(&format!("data-{key}"), value);
            }
        }

        fn save_file(&self, file: SaveRequest) -> Result<String, String> {
            download(
                &file.name,
                &format!("{};base64", file.mime),
                &contraction_lab::ui::export::base64(&file.bytes),
            )
        }

        fn pick_scenario(&self) -> bool {
            use eframe::wasm_bindgen::closure::Closure;
            let Some(document) = web_sys::window().and_then(|w| w.document()) else {
                return false;
            };
            let Ok(input) = document
                .create_element("input")
                .map(|e| e.unchecked_into::<web_sys::HtmlInputElement>())
            else {
                return false;
            };
            input.set_type("file");
            input.set_accept(".toml,text/plain");
            let reader = input.clone();
            let on_change = Closure::once_into_js(move || {
                let Some(file) = reader.files().and_then(|list| list.get(0)) else {
                    return;
                };
                let name = file.name();
                wasm_bindgen_futures::spawn_local(async move {
                    if let Ok(text) = wasm_bindgen_futures::JsFuture::from(file.text()).await
                        && let Some(text) = text.as_string()
                    {
                        PICKED.with(|p| *p.borrow_mut() = Some((name, text)));
                    }
                });
            });
            input.set_onchange(Some(on_change.unchecked_ref()));
            input.click();
            true
        }

        fn take_picked(&self) -> Option<(String, String)> {
            // A file the user picked, or a scenario a changed URL hash names.
            PICKED
                .with(|p| p.borrow_mut().take())
                .or_else(scenario_from_hash_change)
        }
    }

    thread_local! {
        /// A file the user picked, once read (the browser reads it asynchronously).
        static PICKED: std::cell::RefCell<Option<(String, String)>> = const { std::cell::RefCell::new(None) };
    }
}
