//! The browser host: no threads (the web workers, [`workers`], take the analysis), links in
//! the URL hash ([`url`]), files as downloads and uploads, the page title and `data-*`
//! reports on `<body>`, and the page's WebGL2 (or WebGPU) device for the heatmap's preview.

use contraction_lab::ui::{GpuHeatmapRequest, Platform, SaveRequest};
use eframe::wasm_bindgen::JsCast as _;

use super::gpu_preview::GpuPreview;
use super::{url, workers};

/// No threads: the analysis goes to the web workers ([`workers`]) once they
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

    fn gpu_heatmap(&self, r: &GpuHeatmapRequest<'_>) -> Option<Result<egui::TextureId, String>> {
        self.gpu.as_ref()?.draw(r)
    }

    fn gpu_name(&self) -> Option<String> {
        self.gpu.as_ref().map(GpuPreview::name)
    }

    fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
        false
    }

    fn workers(&self) -> usize {
        workers::workers()
    }

    fn wakes_on_reply(&self) -> bool {
        workers::workers() > 0
    }

    fn post(
        &self,
        request: &contraction_lab::jobs::Request,
    ) -> Option<Box<dyn contraction_lab::jobs::Reply>> {
        workers::post(request)
    }

    fn share(&self, scenario_toml: &str) -> Option<String> {
        url::share(scenario_toml)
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
            &contraction_lab::ui::figure::base64(&file.bytes),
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
            .or_else(url::scenario_from_hash_change)
    }
}

thread_local! {
    /// A file the user picked, once read (the browser reads it asynchronously).
    static PICKED: std::cell::RefCell<Option<(String, String)>> = const { std::cell::RefCell::new(None) };
}
