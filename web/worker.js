// A web worker of contraction-lab: the same wasm module as the page (handed over compiled,
// in the first message), answering the page's requests (src/ui/remote.rs) with bytes that
// are transferred back, not copied. See src/web_workers.rs for the page's side.
import init, { worker_serve, worker_warm_up } from "./contraction-lab.js";

let ready = null;
self.onmessage = async (event) => {
  const message = event.data;
  if (message.module) {
    ready = init({ module_or_path: message.module }).then(() => {
      // Lets V8 optimise the hot functions before the first real request (see
      // worker_warm_up in src/web_workers.rs).
      worker_warm_up();
      self.postMessage({ ready: true });
    });
    return;
  }
  try {
    await ready;
    const bytes = worker_serve(message.request);
    self.postMessage({ id: message.id, bytes }, [bytes.buffer]);
  } catch (error) {
    self.postMessage({ id: message.id, error: String(error) });
  }
};
