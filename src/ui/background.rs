//! One type for every piece of work that outlives a frame: the analysis of the system on
//! screen, the certifier, the largest-box search and the synthesis.
//!
//! A [`Job`] is resumable: [`Job::advance`] works for a time budget and says whether it is
//! done, [`Job::finish`] turns it into its result. A [`Background`] runs a job on a worker
//! thread where the platform has threads ([`Background::spawn`]) and otherwise, or when the
//! job must stay at hand (the certifier can be stopped for a partial answer), advances it a
//! slice per frame on the UI thread ([`Background::in_frames`]). Either way the UI polls it
//! once per frame with [`Background::poll`].

use std::sync::mpsc;
use std::sync::{Arc, Mutex};

use super::platform::Platform;

/// The UI thread's share of a frame for in-frame work (s).
pub const FRAME_BUDGET_SECS: f64 = 0.008;

/// A resumable computation.
pub trait Job: Send + 'static {
    /// What the finished job yields.
    type Output: Send + 'static;
    /// Works for about `budget_secs` (infinite: to the end); true when [`Job::finish`] may
    /// be called.
    fn advance(&mut self, budget_secs: f64) -> bool;
    /// The result (a partial one when called before `advance` said done, where the job
    /// has such a thing).
    fn finish(self) -> Self::Output;
    /// Fraction done in [0, 1], where the job knows it.
    fn progress(&self) -> Option<f32> {
        None
    }
}

/// A closure run to completion as a job (the synthesis: one LP or cone program chain).
pub struct Once<T, F: FnOnce() -> T> {
    run: Option<F>,
    out: Option<T>,
}

impl<T, F: FnOnce() -> T> Once<T, F> {
    /// The job that calls `run`.
    pub fn new(run: F) -> Self {
        Self {
            run: Some(run),
            out: None,
        }
    }
}

impl<T: Send + 'static, F: FnOnce() -> T + Send + 'static> Job for Once<T, F> {
    type Output = T;

    fn advance(&mut self, _budget_secs: f64) -> bool {
        if let Some(run) = self.run.take() {
            self.out = Some(run());
        }
        true
    }

    fn finish(mut self) -> T {
        self.advance(f64::INFINITY);
        self.out.expect("advance stores the output")
    }
}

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
    /// On a worker thread; the answer arrives through the channel.
    Thread(mpsc::Receiver<J::Output>),
    /// Its result has been taken.
    Spent,
}

impl<J: Job> Background<J> {
    /// Runs the job on a worker thread where `platform` has threads, else in frames. A
    /// synchronous platform (headless rendering) has finished it when this returns: the
    /// next [`poll`](Self::poll) yields it.
    pub fn spawn(job: J, tag: u64, platform: &dyn Platform) -> Self {
        // The job goes through a slot, so that a platform without threads hands it back.
        let slot = Arc::new(Mutex::new(Some(job)));
        let (tx, rx) = mpsc::channel();
        let worker = Arc::clone(&slot);
        let spawned = platform.spawn(Box::new(move || {
            if let Some(mut job) = worker.lock().ok().and_then(|mut s| s.take()) {
                while !job.advance(f64::INFINITY) {}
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
            None => Place::Thread(rx),
        };
        Self { tag, place }
    }

    /// Advances the job a slice per frame on this thread.
    pub fn in_frames(job: J, tag: u64) -> Self {
        Self {
            tag,
            place: Place::Here(job),
        }
    }

    /// What the job was started for.
    pub fn tag(&self) -> u64 {
        self.tag
    }

    /// The job, while it runs on this thread.
    pub fn job(&self) -> Option<&J> {
        match &self.place {
            Place::Here(job) => Some(job),
            Place::Thread(_) | Place::Spent => None,
        }
    }

    /// Fraction done, for a job on this thread that knows it.
    pub fn progress(&self) -> Option<f32> {
        self.job().and_then(Job::progress)
    }

    /// Advances an in-frame job by `budget_secs` or looks for a worker's answer. After
    /// `Ready` or `Lost` the background is spent: drop it.
    pub fn poll(&mut self, budget_secs: f64) -> Poll<J::Output> {
        match &mut self.place {
            Place::Here(job) => {
                if job.advance(budget_secs) {
                    self.take_finished()
                } else {
                    Poll::Pending
                }
            }
            Place::Thread(rx) => match rx.try_recv() {
                Ok(out) => Poll::Ready(out),
                Err(mpsc::TryRecvError::Empty) => Poll::Pending,
                Err(mpsc::TryRecvError::Disconnected) => Poll::Lost,
            },
            Place::Spent => Poll::Lost,
        }
    }

    /// Stops an in-frame job now and takes its (partial) result; a worker's job cannot be
    /// interrupted and yields `None`.
    pub fn stop(self) -> Option<J::Output> {
        match self.place {
            Place::Here(job) => Some(job.finish()),
            Place::Thread(_) | Place::Spent => None,
        }
    }

    fn take_finished(&mut self) -> Poll<J::Output> {
        match std::mem::replace(&mut self.place, Place::Spent) {
            Place::Here(job) => Poll::Ready(job.finish()),
            Place::Thread(_) | Place::Spent => Poll::Lost,
        }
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
    use crate::ui::{NoPlatform, Synchronous};

    /// Counts to a target, one per advance.
    struct Count {
        at: u32,
        to: u32,
    }

    impl Job for Count {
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
        let mut slot = Some(Background::spawn(Count { at: 0, to: 3 }, 7, &NoPlatform));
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

    #[test]
    fn stopping_an_in_frame_job_keeps_its_partial_result() {
        let mut bg = Background::in_frames(Count { at: 0, to: 10 }, 0);
        assert!(matches!(bg.poll(FRAME_BUDGET_SECS), Poll::Pending));
        assert_eq!(bg.stop(), Some(1));
    }
}
