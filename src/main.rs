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
            Ok(Box::new(contraction_lab::ui::app::App::new(
                cc,
                Box::new(native::NativePlatform),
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

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use contraction_lab::ui::Platform;

    /// Threads for background work, files in the working directory.
    pub struct NativePlatform;

    impl Platform for NativePlatform {
        fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
            std::thread::Builder::new()
                .name("analysis".into())
                .spawn(job)
                .is_ok()
        }

        fn save_scenario(&self, name: &str, toml: &str) -> Result<String, String> {
            std::fs::write(name, toml)
                .map(|()| name.to_string())
                .map_err(|e| format!("could not write {name}: {e}"))
        }

        fn save_png(&self, name: &str, png: &[u8]) -> Result<String, String> {
            std::fs::write(name, png)
                .map(|()| name.to_string())
                .map_err(|e| format!("could not write {name}: {e}"))
        }
    }
}

#[cfg(target_arch = "wasm32")]
fn main() {
    use eframe::wasm_bindgen::JsCast as _;
    eframe::WebLogger::init(log::LevelFilter::Warn).ok();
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
        let initial = web::scenario_from_url();
        let start = eframe::WebRunner::new()
            .start(
                canvas,
                eframe::WebOptions::default(),
                Box::new(move |cc| {
                    Ok(Box::new(contraction_lab::ui::app::App::new(
                        cc,
                        Box::new(web::WebPlatform),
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
    use contraction_lab::core::scenario::Scenario;
    use contraction_lab::ui::{Platform, decode_scenario, encode_scenario};
    use eframe::wasm_bindgen::JsCast as _;

    /// No threads: jobs advance a few rows per frame. Links in the URL hash, files as downloads.
    pub struct WebPlatform;

    /// The scenario in `#scenario=…`, if any and valid.
    pub fn scenario_from_url() -> Option<Scenario> {
        let hash = web_sys::window()?.location().hash().ok()?;
        let encoded = hash.strip_prefix("#scenario=")?;
        let text = decode_scenario(encoded)?;
        match Scenario::from_toml(&text) {
            Ok(sc) => Some(sc),
            Err(e) => {
                log::warn!("the scenario in the URL is invalid: {e}");
                None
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
        fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
            false
        }

        fn share(&self, scenario_toml: &str) -> Option<String> {
            let location = web_sys::window()?.location();
            location
                .set_hash(&format!("scenario={}", encode_scenario(scenario_toml)))
                .ok()?;
            location.href().ok()
        }

        fn show_title(&self, title: &str) {
            if let Some(d) = web_sys::window().and_then(|w| w.document()) {
                d.set_title(title);
            }
        }

        fn save_scenario(&self, name: &str, toml: &str) -> Result<String, String> {
            download(name, "text/plain;charset=utf-8", &encode_scenario(toml))
        }
    }
}
