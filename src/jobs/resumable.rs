//! The one shape of every computation that outlives a frame: [`Resumable::advance`] works
//! for a time budget and says whether it is done, [`Resumable::finish`] turns it into its
//! result. The analysis, the conditions check, the projection, the box search, the
//! certificate and the synthesis all advance this way, whatever their own unit of work
//! (rows of a map, chunks of a grid, boxes, one whole LP chain).

/// A computation that can stop after a time budget and go on later.
pub trait Resumable {
    /// What the finished computation yields.
    type Output;
    /// Works for about `budget_secs` seconds (at least one unit of work; infinite: to the
    /// end; 0 from a poll means the frame's share is spent and it is not called); true
    /// when [`finish`](Self::finish) yields the whole result.
    fn advance(&mut self, budget_secs: f64) -> bool;
    /// The result: a partial one when called before `advance` said done, where the
    /// computation has such a thing (the certificate keeps what it proved); otherwise it
    /// runs to the end first.
    fn finish(self) -> Self::Output
    where
        Self: Sized;
    /// Fraction done in [0, 1], where the computation knows it.
    fn progress(&self) -> Option<f32> {
        None
    }
}

/// A [`Resumable`] that a [`Background`](super::Background) may carry to another thread.
pub trait Job: Resumable<Output: Send + 'static> + Send + 'static {}

impl<T: Resumable<Output: Send + 'static> + Send + 'static> Job for T {}

/// Repeats `step` (one unit of work; true when all is done) until it is done or
/// `budget_secs` have passed, at least once: the time loop of a [`Resumable::advance`]
/// over units of work. True when done.
pub fn within_budget(budget_secs: f64, mut step: impl FnMut() -> bool) -> bool {
    let start = web_time::Instant::now();
    loop {
        if step() {
            return true;
        }
        if start.elapsed().as_secs_f64() > budget_secs {
            return false;
        }
    }
}
