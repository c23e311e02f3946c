//! Where jobs run, as far as the jobs layer needs to know: threads ([`Executor::spawn`]),
//! and workers (other instances of this program: the web build's Web Workers) that take
//! [`Request`]s ([`Executor::post`]) and answer through a [`Reply`]. The host provides it
//! (the UI's `Platform` is one).

use super::request::Request;

/// Threads and workers for background work.
pub trait Executor {
    /// Runs a job on another thread; false where threads are unavailable (web), in which
    /// case the job advances a slice per frame.
    fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool;
    /// How many workers take [`Request`]s now; 0 where there are none or none has started
    /// yet.
    fn workers(&self) -> usize {
        0
    }
    /// Sends a request to the least busy worker; its answer arrives through the handle.
    fn post(&self, _request: &Request) -> Option<Box<dyn Reply>> {
        None
    }
}

/// An answer on its way from a worker; dropping it tells the host nobody waits for it.
pub trait Reply {
    /// The answer, once it has arrived.
    fn take(&mut self) -> Option<Result<Vec<u8>, String>>;
}
