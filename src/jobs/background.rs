//! The executor: one type for every piece of work that outlives a frame (the analysis of
//! the system on screen, the certifier, the largest-box search and the synthesis).
//!
//! A [`Background`] runs a [`Job`] (a [`Resumable`] that may change
//! threads) on a worker thread where the [`Executor`] has threads ([`Background::spawn`])
//! and otherwise, or when the job must stay at hand (the certifier can be stopped for a
//! partial answer), advances it a slice per frame on the UI thread
//! ([`Background::in_frames`]). A job that another instance of the program can compute
//! ([`Remote`]: the web build's workers) is sent there by [`Background::spawn_remote`];
//! when the answer is in, or the worker fails, it goes on here. Either way the UI polls it
//! once per frame with [`Background::poll`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};

use super::executor::{Executor, Reply};
use super::request::{Remote, RemoteError};
use super::resumable::{Job, Resumable};

/// The UI thread's share of a frame for in-frame work (s).
pub const FRAME_BUDGET_SECS: f64 = 0.008;

/// Reading answers for longer than this (s) leaves their use to the next frame, so that one
/// frame does not both decode megabytes of maps and draw them. Reading a 512² analysis
/// (8 MB) takes 2–5 ms in the browser, so it is used in the frame that read it: waiting a
/// frame cost ~100 ms there, where a software rasterizer paces the frames.
const LONG_READ_SECS: f64 = 0.010;

/// How long a worker thread advances a job before it looks whether the job was dropped (s).
const THREAD_SLICE_SECS: f64 = 0.05;

/// What a poll found.
#[derive(Debug)]
pub enum Poll<T> {
    /// Still running.
    Pending,
    /// Finished with this result.
    Ready(T),
    /// The worker went away without an answer (it panicked).
    Lost,
}

/// A job in the background, tagged with what it was started for (a request or system
/// generation), so that a result for something older can be recognised.
pub struct Background<J: Job> {
    tag: u64,
    place: Place<J>,
}

enum Place<J: Job> {
    /// Advanced here, a slice per frame.
    Here(J),
    /// On a worker thread; the answer arrives through the channel. Dropping the flag's
    /// owner ([`Cancel`]) tells the worker to stop at its next slice.
    Thread {
        /// Where the answer arrives.
        answer: mpsc::Receiver<J::Output>,
        /// Held for its drop.
        _cancel: Cancel,
    },
    /// On a worker (web); once its answer is in, the job goes on here.
    Remote(OnWorker<J>),
    /// Its result has been taken.
    Spent,
}

/// A job a worker computes, with the answer on its way.
struct OnWorker<J: Job> {
    job: J,
    reply: Box<dyn Reply>,
    absorb: fn(&mut J, &[u8]) -> Result<(), RemoteError>,
}

/// Where a job on a worker stands.
enum Collected {
    /// The answer is still on its way.
    Waiting,
    /// The answer is in.
    All,
    /// The worker failed or answered nonsense: the job goes on here.
    Failed(RemoteError),
}

impl<J: Job> OnWorker<J> {
    /// Takes in the answer if it has arrived.
    fn collect(&mut self) -> Collected {
        match self.reply.take() {
            None => Collected::Waiting,
            Some(Ok(bytes)) => match (self.absorb)(&mut self.job, &bytes) {
                Ok(()) => Collected::All,
                Err(e) => Collected::Failed(e),
            },
            Some(Err(e)) => Collected::Failed(RemoteError::Worker(e)),
        }
    }
}

impl<J: Job> Background<J> {
    /// Runs the job on a worker thread where `executor` has threads, else in frames. A
    /// synchronous executor (headless rendering) has finished it when this returns: the
    /// next [`poll`](Self::poll) yields it.
    pub fn spawn<E: Executor + ?Sized>(job: J, tag: u64, executor: &E) -> Self {
        // The job goes through a slot, so that an executor without threads hands it back.
        let slot = Arc::new(Mutex::new(Some(job)));
        let (tx, rx) = mpsc::channel();
        let worker = Arc::clone(&slot);
        let cancel = Cancel::default();
        let cancelled = Arc::clone(&cancel.0);
        let spawned = executor.spawn(Box::new(move || {
            if let Some(mut job) = worker.lock().ok().and_then(|mut s| s.take()) {
                while !job.advance(THREAD_SLICE_SECS) {
                    if cancelled.load(Ordering::Relaxed) {
                        return;
                    }
                }
                let _ = tx.send(job.finish());
            }
        }));
        let here = if spawned {
            None
        } else {
            slot.lock().ok().and_then(|mut s| s.take())
        };
        let place = match here {
            Some(job) => Place::Here(job),
            None => Place::Thread {
                answer: rx,
                _cancel: cancel,
            },
        };
        Self { tag, place }
    }

    /// Sends the job to one of the executor's workers where it has any (web), else as
    /// [`spawn`](Self::spawn). A worker that fails hands the job back to this thread.
    pub fn spawn_remote<E: Executor + ?Sized>(mut job: J, tag: u64, executor: &E) -> Self
    where
        J: Remote,
    {
        if executor.workers() == 0 {
            return Self::spawn(job, tag, executor);
        }
        match job.request().and_then(|r| executor.post(&r)) {
            Some(reply) => Self {
                tag,
                place: Place::Remote(OnWorker {
                    job,
                    reply,
                    absorb: <J as Remote>::absorb,
                }),
            },
            None => Self::spawn(job, tag, executor),
        }
    }

    /// Advances the job a slice per frame on this thread.
    pub fn in_frames(job: J, tag: u64) -> Self {
        Self {
            tag,
            place: Place::Here(job),
        }
    }

    /// The same job, for `tag` (work started ahead of what it turned out to be for).
    pub fn retagged(self, tag: u64) -> Self {
        Self { tag, ..self }
    }

    /// What the job was started for.
    pub fn tag(&self) -> u64 {
        self.tag
    }

    /// Whether it is on a worker (nothing advances it in frames until the worker answers).
    pub fn on_workers(&self) -> bool {
        matches!(self.place, Place::Remote(_))
    }

    /// The job, while it runs on this thread.
    pub fn job(&self) -> Option<&J> {
        match &self.place {
            Place::Here(job) => Some(job),
            Place::Thread { .. } | Place::Remote(_) | Place::Spent => None,
        }
    }

    /// Fraction done, for a job on this thread that knows it (on a worker: 0 until the
    /// answer is in).
    pub fn progress(&self) -> Option<f32> {
        match &self.place {
            Place::Remote(_) => Some(0.0),
            _ => self.job().and_then(Resumable::progress),
        }
    }

    /// Advances an in-frame job by `budget_secs` (not at all when it is 0: the frame's share
    /// is spent) or looks for a worker's answer. After `Ready` or `Lost` the background is
    /// spent: drop it.
    pub fn poll(&mut self, budget_secs: f64) -> Poll<J::Output> {
        match &mut self.place {
            Place::Here(_) if budget_secs <= 0.0 => Poll::Pending,
            Place::Here(job) => {
                if job.advance(budget_secs) {
                    self.take_finished()
                } else {
                    Poll::Pending
                }
            }
            Place::Thread { answer, .. } => match answer.try_recv() {
                Ok(out) => Poll::Ready(out),
                Err(mpsc::TryRecvError::Empty) => Poll::Pending,
                Err(mpsc::TryRecvError::Disconnected) => Poll::Lost,
            },
            Place::Remote(on) => match (web_time::Instant::now(), on.collect()) {
                (_, Collected::Waiting) => Poll::Pending,
                // A frame that read answers for long does not also finish the job with them:
                // that is the next frame's; a quick read is used at once.
                (reading, Collected::All) => {
                    self.bring_home();
                    if reading.elapsed().as_secs_f64() > LONG_READ_SECS {
                        Poll::Pending
                    } else {
                        self.poll(budget_secs)
                    }
                }
                (_, Collected::Failed(e)) => {
                    log::warn!("{e}; going on without workers");
                    self.bring_home();
                    Poll::Pending
                }
            },
            Place::Spent => Poll::Lost,
        }
    }

    /// A job that was on a worker goes on here.
    fn bring_home(&mut self) {
        if let Place::Remote(on) = std::mem::replace(&mut self.place, Place::Spent) {
            self.place = Place::Here(on.job);
        }
    }

    /// Stops an in-frame job now and takes its (partial) result; a worker's job cannot be
    /// interrupted and yields `None`.
    pub fn stop(self) -> Option<J::Output> {
        match self.place {
            Place::Here(job) => Some(job.finish()),
            Place::Remote(on) => Some(on.job.finish()),
            Place::Thread { .. } | Place::Spent => None,
        }
    }

    fn take_finished(&mut self) -> Poll<J::Output> {
        match std::mem::replace(&mut self.place, Place::Spent) {
            Place::Here(job) => Poll::Ready(job.finish()),
            Place::Thread { .. } | Place::Remote(_) | Place::Spent => Poll::Lost,
        }
    }
}

/// The stop flag of a job on a worker thread, raised when the [`Background`] that owns it
/// is dropped (a result nobody will read is not worth computing).
#[derive(Default)]
struct Cancel(Arc<AtomicBool>);

impl Drop for Cancel {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Polls an optional background once, clearing it when it has answered (or was lost).
pub fn poll_slot<J: Job>(slot: &mut Option<Background<J>>, budget_secs: f64) -> Option<J::Output> {
    let bg = slot.as_mut()?;
    match bg.poll(budget_secs) {
        Poll::Pending => None,
        Poll::Ready(out) => {
            *slot = None;
            Some(out)
        }
        Poll::Lost => {
            *slot = None;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// No threads: jobs advance in frames.
    struct NoThreads;

    impl Executor for NoThreads {
        fn spawn(&self, _job: Box<dyn FnOnce() + Send>) -> bool {
            false
        }
    }

    /// Runs a job to its end on the caller's thread (the headless renderer's way).
    struct Synchronous;

    impl Executor for Synchronous {
        fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
            job();
            true
        }
    }

    /// Counts to a target, one per advance.
    struct Count {
        at: u32,
        to: u32,
    }

    impl Resumable for Count {
        type Output = u32;
        fn advance(&mut self, _budget_secs: f64) -> bool {
            self.at += 1;
            self.at >= self.to
        }
        fn finish(self) -> u32 {
            self.at
        }
    }

    #[test]
    fn without_threads_a_job_advances_once_per_poll_and_answers_once() {
        let mut slot = Some(Background::spawn(Count { at: 0, to: 3 }, 7, &NoThreads));
        assert_eq!(slot.as_ref().map(Background::tag), Some(7));
        assert_eq!(poll_slot(&mut slot, FRAME_BUDGET_SECS), None);
        assert_eq!(poll_slot(&mut slot, FRAME_BUDGET_SECS), None);
        assert_eq!(poll_slot(&mut slot, FRAME_BUDGET_SECS), Some(3));
        assert!(slot.is_none(), "a spent background is cleared");
    }

    #[test]
    fn a_synchronous_platform_has_answered_at_the_first_poll() {
        let mut slot = Some(Background::spawn(Count { at: 0, to: 5 }, 0, &Synchronous));
        assert!(
            slot.as_ref().unwrap().job().is_none(),
            "it ran on the 'worker'"
        );
        assert_eq!(poll_slot(&mut slot, 0.0), Some(5));
    }

    /// Runs jobs on real threads.
    struct Threads;

    impl Executor for Threads {
        fn spawn(&self, job: Box<dyn FnOnce() + Send>) -> bool {
            std::thread::spawn(job);
            true
        }
    }

    /// Never done; counts its slices where the test can see them.
    struct Endless(Arc<std::sync::atomic::AtomicUsize>);

    impl Resumable for Endless {
        type Output = ();
        fn advance(&mut self, budget_secs: f64) -> bool {
            std::thread::sleep(std::time::Duration::from_secs_f64(budget_secs.min(0.001)));
            self.0.fetch_add(1, Ordering::Relaxed);
            false
        }
        fn finish(self) {}
    }

    #[test]
    fn dropping_a_background_stops_its_worker_thread() {
        let slices = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let bg = Background::spawn(Endless(Arc::clone(&slices)), 0, &Threads);
        let wait_for_slices = |more: usize| {
            let from = slices.load(Ordering::Relaxed);
            let start = std::time::Instant::now();
            while slices.load(Ordering::Relaxed) < from + more {
                assert!(
                    start.elapsed().as_secs() < 10,
                    "the worker does not advance"
                );
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        };
        wait_for_slices(3);
        drop(bg);
        // At most the slice in progress finishes after the drop.
        std::thread::sleep(std::time::Duration::from_millis(20));
        let after = slices.load(Ordering::Relaxed);
        std::thread::sleep(std::time::Duration::from_millis(50));
        assert_eq!(slices.load(Ordering::Relaxed), after, "the worker stopped");
    }

    #[test]
    fn stopping_an_in_frame_job_keeps_its_partial_result() {
        let mut bg = Background::in_frames(Count { at: 0, to: 10 }, 0);
        assert!(matches!(bg.poll(FRAME_BUDGET_SECS), Poll::Pending));
        assert_eq!(bg.stop(), Some(1));
    }
}
