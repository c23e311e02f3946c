//! The jobs layer: work that outlives a frame, between the UI and the core, egui-free
//! (it imports [`crate::core`] only; checked by the layering test).
//!
//! - [`resumable`] — [`Resumable`], the one `advance(budget)` shape of every job, and
//!   [`Job`] (one that may change threads);
//! - [`background`] — the executor: [`Background`] runs a job on a thread, on a worker or
//!   in slices per frame; [`executor`] — [`Executor`], the threads and workers the host
//!   lends it, and [`Reply`], an answer on its way;
//! - [`request`] — [`Request`], a job for a worker as plain data, and [`Remote`], a job that
//!   a worker can compute; [`wire`] — the answers' bytes; [`serve`](mod@serve) — where a
//!   worker's request is answered ([`serve_json`], what the web worker runs);
//! - one file per job: [`analysis`] (the window's maps, Σ, nullclines, equilibria),
//!   [`conditions`] (the three conditions over C_d), [`largest_box`] (the largest-box search),
//!   [`synthesis`] (the synthesis and the metric search), [`certificate`] (the certifier),
//!   [`projection`] (the worst over the hidden states and its guard), [`sweep`] (the
//!   parameter plane, cell by cell), [`separatrices`] (a saddle's separatrices by the
//!   simulator, a stretch at a time); [`pairs`] — the trajectory pairs the playground keeps
//!   (`Pairs`, `PairResult`, simulated for the system on screen, their CSV).

pub mod analysis;
pub mod background;
pub mod certificate;
pub mod conditions;
pub mod executor;
pub mod largest_box;
pub mod pairs;
pub mod projection;
pub mod request;
pub mod resumable;
pub mod separatrices;
pub mod serve;
pub mod sweep;
pub mod synthesis;
pub mod wire;

pub use background::{Background, FRAME_BUDGET_SECS, Poll, poll_slot};
pub use executor::{Executor, Reply};
pub use request::{Remote, RemoteError, Request};
pub use resumable::{Job, Resumable, within_budget};
pub use serve::{serve, serve_json};
