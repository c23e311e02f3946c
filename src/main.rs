//! The binary: the CLI and the desktop window natively, the page in the browser. The
//! platform's services are [`host`]'s; only this file and `host/` know the target.

mod host;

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
            let platform = host::native::NativePlatform::new(cc.wgpu_render_state.as_ref());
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

#[cfg(target_arch = "wasm32")]
fn main() {
    use eframe::wasm_bindgen::JsCast as _;
    eframe::WebLogger::init(log::LevelFilter::Warn).ok();
    host::panic::show_panics();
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
        host::workers::start();
        let initial = host::url::scenario_from_url();
        let start = eframe::WebRunner::new()
            .start(
                canvas,
                eframe::WebOptions {
                    dithering: false,
                    ..Default::default()
                },
                Box::new(move |cc| {
                    host::workers::wake_on_reply(cc.egui_ctx.clone());
                    Ok(Box::new(contraction_lab::ui::app::App::new(
                        cc,
                        Box::new(host::web::WebPlatform::new(cc.wgpu_render_state.as_ref())),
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
