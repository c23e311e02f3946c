//! The web build's workers: Web Workers that run this same wasm module (compiled once by
//! the page, `web/index.html`, and handed to each worker) and answer the UI's
//! [`Request`]s with [`serve_json`], so that the maps and the conditions check use every
//! core while the page's thread only draws. Plain module workers, no shared memory: it
//! works from any static server, without cross-origin isolation headers. Where workers
//! cannot start, [`workers`] stays 0 and the jobs run in slices per frame.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};

use contraction_lab::ui::remote::{Reply, Request, serve_json};
use eframe::wasm_bindgen::JsCast as _;
use eframe::wasm_bindgen::prelude::*;

/// The worker's entry point (called by `web/worker.js`): a JSON [`Request`] in, the
/// answer's bytes out (a `Uint8Array` that the worker transfers back).
#[wasm_bindgen]
pub fn worker_serve(request: &str) -> Result<Vec<u8>, JsValue> {
    serve_json(request).map_err(|e| JsValue::from_str(&e))
}

/// Runs the analysis and the conditions check of two shipped scenarios (2 and 3 states) on
/// small grids, once, when a worker has started (`web/worker.js`). V8 first runs wasm with
/// its baseline compiler and optimises a function once it has been called often enough;
/// without this, the first real request (a 512² map) runs several times slower than the
/// next ones.
#[wasm_bindgen]
pub fn worker_warm_up() {
    use contraction_lab::core::analysis::Slice;
    use contraction_lab::core::model::reference::shipped;
    use contraction_lab::core::model::system::System;
    for stem in ["example1", "three_state"] {
        let scenario = shipped(stem);
        let Ok(sys) = System::new(&scenario) else {
            continue;
        };
        let slice = Slice::from_system(&sys);
        for request in [
            Request::Analysis {
                scenario: scenario.clone(),
                slice,
                nx: 96,
                ny: 96,
            },
            Request::Conditions { scenario, grid: 9 },
        ] {
            let _ = contraction_lab::ui::remote::serve(&request);
        }
    }
}

/// One worker and what it is doing. Requests may be posted before it has instantiated
/// the module: the browser queues them and the worker answers them in order once it has.
struct Slot {
    worker: web_sys::Worker,
    /// It failed (a trap leaves a wasm instance unusable, a script that does not load
    /// fires `error`): no more requests; those in flight are answered with the failure.
    dead: bool,
    /// The requests it has not answered yet.
    in_flight: Vec<u64>,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::Event)>,
}

/// The workers and the answers that arrived.
#[derive(Default)]
struct Pool {
    slots: Vec<Slot>,
    next_id: u64,
    /// Requests whose answer someone waits for.
    waiting: HashSet<u64>,
    replies: HashMap<u64, Result<Vec<u8>, String>>,
}

thread_local! {
    static POOL: RefCell<Pool> = RefCell::new(Pool::default());
    /// The app's egui context, which a reply asks for a frame.
    static WAKE: RefCell<Option<egui::Context>> = const { RefCell::new(None) };
}

/// From now on a reply asks `ctx` for a frame at once (the playground then need not repaint
/// while it waits; see `Platform::wakes_on_reply`).
pub fn wake_on_reply(ctx: egui::Context) {
    WAKE.with(|w| *w.borrow_mut() = Some(ctx));
}

/// Starts one worker per core the browser reports but one (which the page's thread and the
/// browser's compositor keep; at least one worker, at most 8), each given the module the
/// page compiled (`globalThis.contractionLabModule`); without it, no workers.
pub fn start() {
    let Some(window) = web_sys::window() else {
        return;
    };
    let module = js_sys::Reflect::get(&js_sys::global(), &"contractionLabModule".into())
        .ok()
        .filter(|m| m.is_instance_of::<js_sys::WebAssembly::Module>());
    let Some(module) = module else {
        log::warn!("no compiled module on the page: the analysis runs in frames");
        return;
    };
    let cores = window.navigator().hardware_concurrency();
    let count = if cores.is_finite() && cores >= 1.0 {
        (cores as usize - 1).clamp(1, 8)
    } else {
        1
    };
    for index in 0..count {
        match spawn(index, &module) {
            Ok(slot) => POOL.with(|p| p.borrow_mut().slots.push(slot)),
            Err(e) => {
                log::warn!("a web worker could not start ({e:?}): the analysis runs in frames");
                break;
            }
        }
    }
}

fn spawn(index: usize, module: &JsValue) -> Result<Slot, JsValue> {
    let options = web_sys::WorkerOptions::new();
    options.set_type(web_sys::WorkerType::Module);
    let worker = web_sys::Worker::new_with_options("./worker.js", &options)?;
    let on_message =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
            on_message(index, &event.data())
        });
    worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
    let on_error = Closure::<dyn FnMut(web_sys::Event)>::new(move |_event: web_sys::Event| {
        fail(index, "the worker could not run");
    });
    worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
    let init = js_sys::Object::new();
    js_sys::Reflect::set(&init, &"module".into(), module)?;
    worker.post_message(&init)?;
    Ok(Slot {
        worker,
        dead: false,
        in_flight: Vec::new(),
        _on_message: on_message,
        _on_error: on_error,
    })
}

/// Worker `index` is dead: what it had in flight is answered with `why`.
fn fail(index: usize, why: &str) {
    POOL.with(|p| {
        let mut pool = p.borrow_mut();
        let Some(slot) = pool.slots.get_mut(index) else {
            return;
        };
        slot.dead = true;
        let lost = std::mem::take(&mut slot.in_flight);
        for id in lost {
            if pool.waiting.remove(&id) {
                pool.replies.insert(id, Err(why.to_string()));
            }
        }
    });
    wake();
}

/// A message from worker `index`: `{ready}`, `{id, bytes}` or `{id, error}` (after
/// which the worker is not used again).
fn on_message(index: usize, data: &JsValue) {
    let get = |key: &str| js_sys::Reflect::get(data, &key.into()).ok();
    if get("ready").is_some_and(|v| v.is_truthy()) {
        return;
    }
    let Some(id) = get("id").and_then(|v| v.as_f64()).map(|v| v as u64) else {
        return;
    };
    let bytes = get("bytes").filter(|b| b.is_instance_of::<js_sys::Uint8Array>());
    let Some(bytes) = bytes else {
        let why = get("error").and_then(|e| e.as_string());
        fail(
            index,
            &why.unwrap_or_else(|| "the worker gave no answer".into()),
        );
        return;
    };
    POOL.with(|p| {
        let mut pool = p.borrow_mut();
        if let Some(slot) = pool.slots.get_mut(index) {
            slot.in_flight.retain(|&i| i != id);
        }
        if pool.waiting.remove(&id) {
            pool.replies
                .insert(id, Ok(js_sys::Uint8Array::new(&bytes).to_vec()));
        }
    });
    wake();
}

/// Asks the app for a frame (a reply or a failure is there to be taken).
fn wake() {
    WAKE.with(|w| {
        if let Some(ctx) = w.borrow().as_ref() {
            ctx.request_repaint();
        }
    });
}

/// Workers that take requests (started, not failed).
pub fn workers() -> usize {
    POOL.with(|p| p.borrow().slots.iter().filter(|s| !s.dead).count())
}

/// Sends a request to the least busy worker.
pub fn post(request: &Request) -> Option<Box<dyn Reply>> {
    let json = serde_json::to_string(request).ok()?;
    POOL.with(|p| {
        let mut pool = p.borrow_mut();
        let id = pool.next_id;
        let slot = pool
            .slots
            .iter_mut()
            .filter(|s| !s.dead)
            .min_by_key(|s| s.in_flight.len())?;
        let message = js_sys::Object::new();
        js_sys::Reflect::set(&message, &"id".into(), &JsValue::from_f64(id as f64)).ok()?;
        js_sys::Reflect::set(&message, &"request".into(), &json.into()).ok()?;
        slot.worker.post_message(&message).ok()?;
        slot.in_flight.push(id);
        pool.next_id += 1;
        pool.waiting.insert(id);
        Some(Box::new(WebReply(id)) as Box<dyn Reply>)
    })
}

/// An answer on its way; dropped, nobody waits for it and it is discarded on arrival.
struct WebReply(u64);

impl Reply for WebReply {
    fn take(&mut self) -> Option<Result<Vec<u8>, String>> {
        POOL.with(|p| p.borrow_mut().replies.remove(&self.0))
    }
}

impl Drop for WebReply {
    fn drop(&mut self) {
        POOL.with(|p| {
            let mut pool = p.borrow_mut();
            pool.waiting.remove(&self.0);
            pool.replies.remove(&self.0);
        });
    }
}
