//! The web page's panic display: a panic anywhere shows its message over the canvas with a
//! reload button, instead of a frozen page.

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
