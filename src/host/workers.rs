//! The web build's workers: Web Workers that run this same wasm module (compiled once by
//! the page, `web/index.html`, and handed to each worker) and answer the UI's
//! [`Request`]s with [`serve_json`], so that the maps and the conditions check use every
//! core while the page's thread only draws. Plain module workers, no shared memory: it
//! works from any static server, without cross-origin isolation headers. Where workers
//! cannot start, [`workers`] stays 0 and the jobs run in slices per frame.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};

use contraction_lab::jobs::{Reply, Request, serve_json};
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
    use contraction_lab::core::model::shipped::shipped;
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
            let _ = contraction_lab::jobs::serve(&request);
        }
    }
}

/// A request that may run long (see [`Request::may_run_long`]) dropped while a worker has
/// been on it this long is not waited for: the worker is stopped and a fresh one takes its
/// other requests (a wasm call cannot be interrupted, and a synthesis or a certificate may
/// hold a worker for seconds after an edit made it stale; a fresh worker is ready in
/// ~0.2 s).
const RESTART_AFTER_SECS: f64 = 0.25;

/// A request posted to a worker and not answered yet.
struct InFlight {
    id: u64,
    /// Its JSON (for a fresh worker after a restart).
    json: String,
    /// Whether it may hold the worker for seconds: only such a request is worth a restart
    /// when dropped. The others (a map, the conditions check) end within a fraction of a
    /// second, and the page's own clock overstates how long a worker has been on them
    /// while typing keeps the page's thread busy: their answers wait in its queue.
    may_run_long: bool,
}

/// One worker and what it is doing. Requests may be posted before it has instantiated
/// the module: it queues them and answers them in order once it has.
struct Slot {
    worker: web_sys::Worker,
    /// Which worker of this slot it is (a restart makes a new one): messages of an earlier
    /// one are ignored.
    generation: u64,
    /// It failed (a trap leaves a wasm instance unusable, a script that does not load
    /// fires `error`): no more requests; those in flight are answered with the failure.
    dead: bool,
    /// It has instantiated the module (it then serves `in_flight` in order).
    ready: bool,
    /// The requests it has not answered yet, in the order it serves them.
    in_flight: Vec<InFlight>,
    /// Since when it has been on the first of `in_flight` (`performance.now()`, seconds).
    head_since: f64,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::Event)>,
}

/// The workers and the answers that arrived.
#[derive(Default)]
struct Pool {
    /// The compiled module every worker instantiates.
    module: Option<JsValue>,
    slots: Vec<Slot>,
    next_id: u64,
    /// Requests whose answer someone waits for.
    waiting: HashSet<u64>,
    replies: HashMap<u64, Result<Vec<u8>, String>>,
    /// Requests answered, those cancelled before a worker started them and the workers
    /// stopped on a stale request (published as `data-workers`).
    answered: u64,
    cancelled: u64,
    restarted: u64,
}

impl Pool {
    /// The counts on `<body>`, for the browser test: `data-workers`.
    fn publish(&self) {
        let live = self.slots.iter().filter(|s| !s.dead).count();
        let text = format!(
            "{live} workers, {} answered, {} cancelled before they started, {} restarted on a stale request",
            self.answered, self.cancelled, self.restarted
        );
        if let Some(body) = web_sys::window()
            .and_then(|w| w.document())
            .and_then(|d| d.body())
        {
            let _ = body.set_attribute("data-workers", &text);
        }
    }

    /// Stops the worker of slot `index` if the request it is on is one nobody waits for
    /// and has held it [`RESTART_AFTER_SECS`]; a fresh worker takes the requests still
    /// waited for.
    fn restart_if_stale(&mut self, index: usize) {
        let Some(module) = self.module.clone() else {
            return;
        };
        let Some(slot) = self.slots.get_mut(index) else {
            return;
        };
        let stale = slot
            .in_flight
            .first()
            .is_some_and(|r| r.may_run_long && !self.waiting.contains(&r.id));
        if slot.dead || !slot.ready || !stale || now_secs() - slot.head_since < RESTART_AFTER_SECS {
            return;
        }
        slot.worker.set_onmessage(None);
        slot.worker.set_onerror(None);
        slot.worker.terminate();
        let waiting = &self.waiting;
        let kept: Vec<InFlight> = std::mem::take(&mut slot.in_flight)
            .into_iter()
            .filter(|r| waiting.contains(&r.id))
            .collect();
        let generation = slot.generation + 1;
        match spawn(index, generation, &module) {
            Ok(mut fresh) => {
                for request in kept {
                    if send(&fresh.worker, request.id, &request.json).is_some() {
                        fresh.in_flight.push(request);
                    } else if self.waiting.remove(&request.id) {
                        self.replies
                            .insert(request.id, Err("a fresh worker took no request".into()));
                    }
                }
                self.slots[index] = fresh;
            }
            Err(e) => {
                let slot = &mut self.slots[index];
                slot.dead = true;
                for request in kept {
                    if self.waiting.remove(&request.id) {
                        self.replies
                            .insert(request.id, Err(format!("no fresh worker: {e:?}")));
                    }
                }
            }
        }
        self.restarted += 1;
        self.publish();
    }
}

thread_local! {
    static POOL: RefCell<Pool> = RefCell::new(Pool::default());
    /// The app's egui context, which a reply asks for a frame.
    static WAKE: RefCell<Option<egui::Context>> = const { RefCell::new(None) };
}

/// The page's clock in seconds.
fn now_secs() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now() / 1e3)
}

/// From now on a reply asks `ctx` for a frame at once (the playground then need not repaint
/// while it waits; see `Platform::wakes_on_reply`).
pub fn wake_on_reply(ctx: egui::Context) {
    WAKE.with(|w| *w.borrow_mut() = Some(ctx));
}

/// Starts one worker per core the browser reports but one (which the page's thread and the
/// browser's compositor keep; at least one worker, at most 8), each given the module the
/// page compiled (`globalThis.contractionLabModule`); without it, no workers. The first is
/// the one the page started while the module compiled ([`early_worker`]), where it did.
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
    POOL.with(|p| p.borrow_mut().module = Some(module.clone()));
    for index in 0..count {
        let started = match (index, early_worker()) {
            (0, Some(early)) => adopt(early, index, 0, &module),
            _ => spawn(index, 0, &module),
        };
        match started {
            Ok(slot) => POOL.with(|p| p.borrow_mut().slots.push(slot)),
            Err(e) => {
                log::warn!("a web worker could not start ({e:?}): the analysis runs in frames");
                break;
            }
        }
    }
}

/// A new worker for slot `index`.
fn spawn(index: usize, generation: u64, module: &JsValue) -> Result<Slot, JsValue> {
    let options = web_sys::WorkerOptions::new();
    options.set_type(web_sys::WorkerType::Module);
    let worker = web_sys::Worker::new_with_options("./worker.js", &options)?;
    adopt((worker, false), index, generation, module)
}

/// Slot `index` for `worker` (`failed`: its script did not load): its messages go to
/// [`on_message`] and it is sent the module.
fn adopt(
    (worker, failed): (web_sys::Worker, bool),
    index: usize,
    generation: u64,
    module: &JsValue,
) -> Result<Slot, JsValue> {
    let on_message =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
            on_message(index, generation, &event.data())
        });
    worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
    let on_error = Closure::<dyn FnMut(web_sys::Event)>::new(move |_event: web_sys::Event| {
        fail(index, generation, "the worker could not run");
    });
    worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
    let init = js_sys::Object::new();
    js_sys::Reflect::set(&init, &"module".into(), module)?;
    worker.post_message(&init)?;
    Ok(Slot {
        worker,
        generation,
        dead: failed,
        ready: false,
        in_flight: Vec::new(),
        head_since: now_secs(),
        _on_message: on_message,
        _on_error: on_error,
    })
}

/// The worker the page started before the module was compiled
/// (`globalThis.contractionLabFirstWorker`, taken once), and whether its script already
/// failed to load.
fn early_worker() -> Option<(web_sys::Worker, bool)> {
    let global = js_sys::global();
    let key = JsValue::from_str("contractionLabFirstWorker");
    let worker = js_sys::Reflect::get(&global, &key)
        .ok()?
        .dyn_into::<web_sys::Worker>()
        .ok()?;
    let _ = js_sys::Reflect::set(&global, &key, &JsValue::UNDEFINED);
    let failed =
        js_sys::Reflect::get(&worker, &"contractionLabFailed".into()).is_ok_and(|v| v.is_truthy());
    Some((worker, failed))
}

/// Posts request `id` (its JSON) to `worker`.
fn send(worker: &web_sys::Worker, id: u64, json: &str) -> Option<()> {
    let message = js_sys::Object::new();
    js_sys::Reflect::set(&message, &"id".into(), &JsValue::from_f64(id as f64)).ok()?;
    js_sys::Reflect::set(&message, &"request".into(), &json.into()).ok()?;
    worker.post_message(&message).ok()
}

/// Runs `f` on slot `index` if its worker is still `generation`.
fn with_slot(index: usize, generation: u64, f: impl FnOnce(&mut Pool, usize)) {
    POOL.with(|p| {
        let mut pool = p.borrow_mut();
        if pool
            .slots
            .get(index)
            .is_some_and(|s| s.generation == generation)
        {
            f(&mut pool, index);
        }
    });
}

/// Worker `index` is dead: what it had in flight is answered with `why`.
fn fail(index: usize, generation: u64, why: &str) {
    with_slot(index, generation, |pool, index| {
        let slot = &mut pool.slots[index];
        slot.dead = true;
        let lost = std::mem::take(&mut slot.in_flight);
        for request in lost {
            if pool.waiting.remove(&request.id) {
                pool.replies.insert(request.id, Err(why.to_string()));
            }
        }
        pool.publish();
    });
    wake();
}

/// Request `id` left slot `index`'s queue (answered or cancelled): the next one starts now.
fn finished(pool: &mut Pool, index: usize, id: u64) {
    let slot = &mut pool.slots[index];
    let was_head = slot.in_flight.first().is_some_and(|r| r.id == id);
    slot.in_flight.retain(|r| r.id != id);
    if was_head {
        slot.head_since = now_secs();
    }
}

/// A message from worker `index`: `{ready}`, `{id, bytes}`, `{id, cancelled}` (see
/// [`WebReply`]'s drop), or `{id, error}` and `{failed}` (after which the worker is not used
/// again).
fn on_message(index: usize, generation: u64, data: &JsValue) {
    let get = |key: &str| js_sys::Reflect::get(data, &key.into()).ok();
    if get("ready").is_some_and(|v| v.is_truthy()) {
        with_slot(index, generation, |pool, index| {
            let slot = &mut pool.slots[index];
            slot.ready = true;
            slot.head_since = now_secs();
            pool.publish();
            pool.restart_if_stale(index);
        });
        return;
    }
    if let Some(why) = get("failed").and_then(|v| v.as_string()) {
        fail(
            index,
            generation,
            &format!("the worker could not start: {why}"),
        );
        return;
    }
    let Some(id) = get("id").and_then(|v| v.as_f64()).map(|v| v as u64) else {
        return;
    };
    if get("cancelled").is_some_and(|v| v.is_truthy()) {
        with_slot(index, generation, |pool, index| {
            finished(pool, index, id);
            pool.cancelled += 1;
            pool.publish();
        });
        return;
    }
    let bytes = get("bytes").and_then(|b| b.dyn_into::<js_sys::Uint8Array>().ok());
    let Some(bytes) = bytes else {
        let why = get("error").and_then(|e| e.as_string());
        fail(
            index,
            generation,
            &why.unwrap_or_else(|| "the worker gave no answer".into()),
        );
        return;
    };
    let mut wanted = false;
    with_slot(index, generation, |pool, index| {
        finished(pool, index, id);
        wanted = pool.waiting.remove(&id);
        if wanted {
            // One copy, into this module's memory (`Uint8Array::new` of it would copy
            // the megabytes once more first).
            pool.replies.insert(id, Ok(bytes.to_vec()));
        }
        pool.answered += 1;
        pool.publish();
        let restarts = pool.restarted;
        pool.restart_if_stale(index);
        // A restart may have answered the requests it could not hand on with a failure.
        wanted |= pool.restarted != restarts;
    });
    // The answer of a dropped request shows nothing: a frame for it would only hold the
    // page's thread (a software rasterizer's ~70 ms) when the awaited answer comes.
    if wanted {
        wake();
    }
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

/// Sends a request to the least busy worker (a worker held by a stale request is first
/// restarted, see [`RESTART_AFTER_SECS`]).
pub fn post(request: &Request) -> Option<Box<dyn Reply>> {
    let json = serde_json::to_string(request).ok()?;
    POOL.with(|p| {
        let mut pool = p.borrow_mut();
        for index in 0..pool.slots.len() {
            pool.restart_if_stale(index);
        }
        let id = pool.next_id;
        let slot = pool
            .slots
            .iter_mut()
            .filter(|s| !s.dead)
            .min_by_key(|s| s.in_flight.len())?;
        send(&slot.worker, id, &json)?;
        if slot.in_flight.is_empty() {
            slot.head_since = now_secs();
        }
        slot.in_flight.push(InFlight {
            id,
            json,
            may_run_long: request.may_run_long(),
        });
        pool.next_id += 1;
        pool.waiting.insert(id);
        Some(Box::new(WebReply(id)) as Box<dyn Reply>)
    })
}

/// An answer on its way; dropped, nobody waits for it: the worker is told to skip the
/// request if it has not started it, a worker that has been on it [`RESTART_AFTER_SECS`]
/// is restarted (checked again whenever a request is posted, taken or answered), and an
/// answer that comes is discarded on arrival.
struct WebReply(u64);

impl Reply for WebReply {
    fn take(&mut self) -> Option<Result<Vec<u8>, String>> {
        POOL.with(|p| {
            let mut pool = p.borrow_mut();
            for index in 0..pool.slots.len() {
                pool.restart_if_stale(index);
            }
            pool.replies.remove(&self.0)
        })
    }
}

impl Drop for WebReply {
    fn drop(&mut self) {
        POOL.with(|p| {
            let mut pool = p.borrow_mut();
            pool.waiting.remove(&self.0);
            pool.replies.remove(&self.0);
            let id = self.0;
            let Some(index) = pool
                .slots
                .iter()
                .position(|s| !s.dead && s.in_flight.iter().any(|r| r.id == id))
            else {
                return;
            };
            let message = js_sys::Object::new();
            let _ = js_sys::Reflect::set(&message, &"cancel".into(), &JsValue::from_f64(id as f64));
            let _ = pool.slots[index].worker.post_message(&message);
            pool.restart_if_stale(index);
        });
    }
}
