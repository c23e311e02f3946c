//! The heatmap's "worst over the hidden states" mode as a background job: the sampled
//! [`Projection`] of the window (rows in slices), then the interval [`Guard`] on a coarse
//! grid of cells, each cell × the hidden states' ranges in C_d. On the web the whole job is
//! one worker's request, answered as bytes.

use std::sync::Arc;

use super::request::{Remote, RemoteError, Request};
use super::resumable::{Resumable, within_budget};
use super::wire::{frame, unframe};
use crate::core::analysis::projection::{Hidden, Projection, WorstRow, assemble, worst_row};
use crate::core::analysis::{Grid, Slice};
use crate::core::model::system::System;
use crate::core::verify::guard::Guard;

/// States evaluated by one projection (a 256² map of a 3-state system: 30 hidden samples).
pub const PROJECTION_STATES: usize = 2_000_000;
/// The projection's resolution at most, per axis.
pub const PROJECTION_POINTS: usize = 256;
/// The guard's cells per axis.
pub const GUARD_CELLS: usize = 32;
/// Judgements per cell at most.
const GUARD_BOXES: usize = 32;

/// A finished projection and what the guard proved.
#[derive(Debug, Clone)]
pub struct Worst {
    /// The system it was computed for.
    pub system: Arc<System>,
    /// The sampled maps.
    pub projection: Projection,
    /// Per guard cell (row-major, y outer, [`GUARD_CELLS`] per axis): all three conditions
    /// proved for every point of the cell and every hidden state in C_d. Empty when the
    /// certifier cannot judge this system (its reason in `guard_error`).
    pub proved: Vec<bool>,
    /// Why there is no guard.
    pub guard_error: Option<String>,
}

impl Worst {
    /// Points where some hidden sample breaks condition 1 or 2.
    pub fn breaking(&self) -> usize {
        let p = &self.projection;
        (0..p.open.values.len())
            .filter(|&i| p.breaks(i, self.system.c_bar()).contains(&true))
            .count()
    }

    /// Cells the guard proved.
    pub fn proved_cells(&self) -> usize {
        self.proved.iter().filter(|&&b| b).count()
    }

    /// The guard cell (along one axis) that holds point `i` of a map of `n` points per axis
    /// (the points span the window, its ends included).
    pub fn cell_of(i: usize, n: usize) -> usize {
        (i * GUARD_CELLS / n.saturating_sub(1).max(1)).min(GUARD_CELLS - 1)
    }

    /// Whether the guard proved the cell of map point (ix, iy).
    pub fn proved_at(&self, ix: usize, iy: usize) -> bool {
        let p = &self.projection;
        let (cx, cy) = (Self::cell_of(ix, p.open.nx), Self::cell_of(iy, p.open.ny));
        self.proved.get(cy * GUARD_CELLS + cx) == Some(&true)
    }

    /// The cell's box: its part of the window × the hidden states' ranges in C_d.
    pub fn cell_box(sys: &System, slice: &Slice, cx: usize, cy: usize) -> Vec<[f64; 2]> {
        let mut region = sys.scenario.region_box();
        // The last cell reaches a little past the window's end: the map's last point,
        // r0 + (n − 1)·(r1 − r0)/(n − 1) in floating point, may round a few ulps above r1.
        let part = |r: [f64; 2], i: usize| {
            let w = (r[1] - r[0]) / GUARD_CELLS as f64;
            let hi = if i + 1 == GUARD_CELLS {
                r[1] + 1e-12 * (r[1] - r[0]).abs()
            } else {
                r[0] + w * (i + 1) as f64
            };
            [r[0] + w * i as f64, hi]
        };
        region[slice.ax] = part(slice.x, cx);
        region[slice.ay] = part(slice.y, cy);
        region
    }
}

/// The projection and its guard as a resumable job.
pub struct ProjectionJob {
    sys: Arc<System>,
    slice: Slice,
    nx: usize,
    ny: usize,
    hidden: Hidden,
    rows: Vec<WorstRow>,
    guard: Option<Result<Guard, String>>,
    proved: Vec<bool>,
    answered: Option<Worst>,
}

impl ProjectionJob {
    /// The projection of `slice` at `nx`×`ny` (at most [`PROJECTION_POINTS`] per axis).
    pub fn new(sys: Arc<System>, slice: Slice, nx: usize, ny: usize) -> Self {
        let (nx, ny) = (
            nx.clamp(2, PROJECTION_POINTS),
            ny.clamp(2, PROJECTION_POINTS),
        );
        let hidden = Hidden::for_window(&sys, &slice, nx * ny, PROJECTION_STATES);
        Self {
            sys,
            slice,
            nx,
            ny,
            hidden,
            rows: Vec::new(),
            guard: None,
            proved: Vec::new(),
            answered: None,
        }
    }

    /// The window it is for.
    pub fn slice(&self) -> &Slice {
        &self.slice
    }

    /// One unit of the next unfinished stage: a block of rows (on all cores natively), the
    /// guard's set-up, or a row of cells. True when all are done.
    fn step(&mut self) -> bool {
        use rayon::prelude::*;
        let cells = GUARD_CELLS * GUARD_CELLS;
        if self.rows.len() < self.ny {
            let from = self.rows.len();
            let to = (from + 4).min(self.ny);
            let (sys, slice, hidden) = (&self.sys, &self.slice, &self.hidden);
            let (nx, ny) = (self.nx, self.ny);
            let block: Vec<WorstRow> = (from..to)
                .into_par_iter()
                .map(|iy| worst_row(sys, slice, hidden, (nx, ny), iy))
                .collect();
            self.rows.extend(block);
            return false;
        }
        let guard = self
            .guard
            .get_or_insert_with(|| Guard::new(&self.sys, 1e-6).map_err(|e| e.to_string()));
        let Ok(guard) = guard else {
            return true;
        };
        if self.proved.len() < cells {
            let cy = self.proved.len() / GUARD_CELLS;
            let (sys, slice) = (&self.sys, &self.slice);
            let row: Vec<bool> = (0..GUARD_CELLS)
                .into_par_iter()
                .map_init(
                    || guard.clone(),
                    |g, cx| g.proves(&Worst::cell_box(sys, slice, cx, cy), GUARD_BOXES),
                )
                .collect();
            self.proved.extend(row);
        }
        self.proved.len() == cells
    }
}

impl Resumable for ProjectionJob {
    type Output = Worst;

    fn advance(&mut self, budget_secs: f64) -> bool {
        self.answered.is_some() || within_budget(budget_secs, || self.step())
    }

    fn progress(&self) -> Option<f32> {
        let cells = (GUARD_CELLS * GUARD_CELLS) as f32;
        Some((self.rows.len() as f32 + self.proved.len() as f32 / cells) / (self.ny as f32 + 1.0))
    }

    fn finish(mut self) -> Worst {
        if let Some(answered) = self.answered.take() {
            return answered;
        }
        while !self.advance(f64::INFINITY) {}
        let guard_error = match &self.guard {
            Some(Err(e)) => Some(e.clone()),
            _ => None,
        };
        Worst {
            projection: assemble(&self.slice, self.hidden, self.nx, self.rows),
            system: self.sys,
            proved: self.proved,
            guard_error,
        }
    }
}

impl Remote for ProjectionJob {
    fn request(&mut self) -> Option<Request> {
        Some(Request::Projection {
            scenario: self.sys.scenario.clone(),
            slice: self.slice.clone(),
            nx: self.nx,
            ny: self.ny,
        })
    }

    fn absorb(&mut self, reply: &[u8]) -> Result<(), RemoteError> {
        self.answered = Some(decode(
            reply,
            &self.sys,
            &self.slice,
            self.hidden.clone(),
            (self.nx, self.ny),
        )?);
        Ok(())
    }
}

/// What of a [`Worst`] is not a map, as JSON beside the maps' bytes.
#[derive(serde::Serialize, serde::Deserialize)]
struct Head {
    nx: usize,
    ny: usize,
    proved: Vec<bool>,
    guard_error: Option<String>,
}

/// A worst-over-hidden answer as bytes: the JSON head (length first, u64 LE), then the maps
/// open, plus, minus and the two sample indices per point, as f64 LE.
pub fn encode(w: &Worst) -> Vec<u8> {
    let p = &w.projection;
    let head = Head {
        nx: p.open.nx,
        ny: p.open.ny,
        proved: w.proved.clone(),
        guard_error: w.guard_error.clone(),
    };
    let index = |at: &[u32]| at.iter().map(|&k| f64::from(k)).collect::<Vec<f64>>();
    let (open_at, closed_at) = (index(&p.open_at), index(&p.closed_at));
    let maps = [
        p.open.values.as_slice(),
        &p.plus.values,
        &p.minus.values,
        &open_at,
        &closed_at,
    ];
    frame(&head, &maps)
}

/// The answer of a worker, for the system, window and samples it was asked for.
fn decode(
    bytes: &[u8],
    sys: &Arc<System>,
    slice: &Slice,
    hidden: Hidden,
    (nx, ny): (usize, usize),
) -> Result<Worst, RemoteError> {
    let malformed = |what: &str| RemoteError::Malformed(what.to_string());
    let (head, maps): (Head, _) = unframe(bytes, 5, nx * ny, nx)?;
    if (head.nx, head.ny) != (nx, ny) {
        return Err(malformed("a map of another size"));
    }
    let mut values = maps.into_iter();
    let mut next = || values.next().ok_or_else(|| malformed("a map is missing"));
    let grid = |values| Grid {
        nx,
        ny,
        values,
        slice: slice.clone(),
    };
    let (open, plus, minus) = (grid(next()?), grid(next()?), grid(next()?));
    let index = |v: Vec<f64>| v.into_iter().map(|k| k as u32).collect();
    let (open_at, closed_at) = (index(next()?), index(next()?));
    let undefined = open.values.iter().filter(|v| v.is_nan()).count();
    Ok(Worst {
        system: Arc::clone(sys),
        projection: Projection {
            slice: slice.clone(),
            hidden,
            open,
            plus,
            minus,
            open_at,
            closed_at,
            undefined,
        },
        proved: head.proved,
        guard_error: head.guard_error,
    })
}
