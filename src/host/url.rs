//! The scenario in the page's URL: `#scenario=…` (a shared link) or `#preset=STEM` (a
//! shipped scenario), read when the page opens and whenever the hash changes, and written
//! when the user shares.

use contraction_lab::ui::{decode_scenario, encode_scenario};

/// The scenario a URL hash names: `#scenario=…` (a shared link) or `#preset=STEM` (a
/// shipped scenario), as (name, TOML text).
fn scenario_text_from_hash(hash: &str) -> Option<(String, String)> {
    if let Some(stem) = hash.strip_prefix("#preset=") {
        return contraction_lab::core::model::shipped::SHIPPED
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
pub fn scenario_from_hash_change() -> Option<(String, String)> {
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

/// Names `scenario_toml` in the URL hash (a shared link) and returns the page's address;
/// the hash then names what is on screen, not a change to open.
pub fn share(scenario_toml: &str) -> Option<String> {
    let location = web_sys::window()?.location();
    location
        .set_hash(&format!("scenario={}", encode_scenario(scenario_toml)))
        .ok()?;
    let hash = location.hash().ok();
    LAST_HASH.with(|h| *h.borrow_mut() = hash);
    location.href().ok()
}
