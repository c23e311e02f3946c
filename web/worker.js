// A web worker of contraction-lab: the same wasm module as the page (handed over compiled,
// in the first message), answering the page's requests (src/jobs/serve.rs) with bytes that
// are transferred back, not copied. See src/host/workers.rs for the page's side.
//
// Requests wait in a queue that is served one at a time, each in its own task, so that a
// `{cancel: id}` the page sent meanwhile (its job was dropped: an edit, another preset)
// is read before the next request starts: a cancelled request is answered
// `{id, cancelled: true}` without being computed. One that has started runs to its end
// (a wasm call cannot be interrupted without shared memory).
import init, { worker_serve, worker_warm_up } from "./contraction-lab.js";

const queue = [];
let ready = false;
let draining = false;
// A task of its own for each request (a message to itself: no timer clamping).
const tick = new MessageChannel();
tick.port1.onmessage = serveNext;

function schedule() {
  if (ready && !draining && queue.length) {
    draining = true;
    tick.port2.postMessage(null);
  }
}

function serveNext() {
  draining = false;
  const next = queue.shift();
  if (next) {
    try {
      const bytes = worker_serve(next.request);
      self.postMessage({ id: next.id, bytes }, [bytes.buffer]);
    } catch (error) {
      self.postMessage({ id: next.id, error: String(error) });
    }
  }
  schedule();
}

self.onmessage = (event) => {
  const message = event.data;
  if (message.module) {
    init({ module_or_path: message.module }).then(() => {
      // Lets V8 optimise the hot functions before the first real request (see
      // worker_warm_up in src/host/workers.rs).
      worker_warm_up();
      ready = true;
      self.postMessage({ ready: true });
      schedule();
    }).catch((error) => self.postMessage({ failed: String(error) }));
    return;
  }
  if (message.cancel !== undefined) {
    const at = queue.findIndex((q) => q.id === message.cancel);
    if (at >= 0) {
      queue.splice(at, 1);
      self.postMessage({ id: message.cancel, cancelled: true });
    }
    return;
  }
  queue.push({ id: message.id, request: message.request });
  schedule();
};
