//! `map`: a μ map over the region box, as little-endian f64 values and a JSON summary.

use std::path::PathBuf;

use clap::Args;

use crate::core::analysis::{self, Slice};
use crate::core::model::system::{Loop, System};

use super::args::{LoopArg, NormArg, Overrides, ScenarioArgs, parse_grid, save};
use super::output::{MapSummary, Nominal, NominalParams, WorstSummary, print_json};
use super::{CliError, Exit};
use crate::jobs::projection::PROJECTION_STATES;
use crate::render::{GpuMap, MapStyle};

/// Arguments of `map`.
#[derive(Debug, Args)]
pub struct MapArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Grid size NX,NY.
    #[arg(long, default_value = "256,256")]
    grid: String,
    /// Norm override.
    #[arg(long)]
    norm: Option<NormArg>,
    /// Which Jacobian.
    #[arg(long = "loop", value_enum, default_value_t = LoopArg::Open)]
    loop_: LoopArg,
    /// Where to write the values (default: nowhere, summary only).
    #[arg(long)]
    out: Option<PathBuf>,
    /// For n > 2: at each point the worst μ over the other states' ranges in C_d (sampled;
    /// the plus and minus loops over S̄⁺ and S̄⁻ only, −∞ where no sample is there), as the
    /// heatmap's "worst over hidden states" mode.
    #[arg(long = "worst-over-hidden")]
    worst_over_hidden: bool,
    /// Compute the map on the GPU (any wgpu adapter, lavapipe included) by the shader
    /// generated from the system's Jacobians, in f32 (see `analysis::wgsl` for the
    /// tolerance against the default f64 map).
    #[arg(long, conflicts_with = "worst_over_hidden")]
    gpu: bool,
}

impl MapArgs {
    /// Computes the map, writes the values (row-major) and prints the summary.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sys = self.scenario.system(&Overrides::norm(self.norm))?;
        let (nx, ny) = parse_grid(&self.grid)?;
        let l = Loop::from(self.loop_);
        let slice = region_slice(&sys);
        let started = web_time::Instant::now();
        let mut device = None;
        let mut gpu_s_plus = None;
        let (g, worst) = if self.gpu {
            let mut gpu = GpuMap::new()?;
            let style = MapStyle {
                closed: false,
                scale: 1.0,
            };
            let maps = gpu.map(&sys, &slice, nx, ny, style)?;
            device = Some(format!("{} ({})", gpu.adapter_name, gpu.backend));
            let s_plus = maps.h.iter().filter(|&&h| h > 0.0).count();
            gpu_s_plus = Some(s_plus as f64 / (nx * ny) as f64);
            let values = match l {
                Loop::Open => maps.open,
                Loop::Plus => maps.plus,
                Loop::Minus => maps.minus,
            };
            let values = values.into_iter().map(f64::from).collect();
            let g = analysis::Grid {
                nx,
                ny,
                values,
                slice: slice.clone(),
            };
            (g, None)
        } else if self.worst_over_hidden {
            let p = analysis::project(&sys, &slice, nx, ny, PROJECTION_STATES);
            let summary = WorstSummary {
                states: p
                    .hidden
                    .axes
                    .iter()
                    .map(|&i| sys.scenario.states[i].clone())
                    .collect(),
                per_axis: p.hidden.per_axis,
                breaking: (0..nx * ny)
                    .filter(|&i| p.breaks(i, sys.c_bar()).contains(&true))
                    .count(),
            };
            let g = match l {
                Loop::Open => p.open,
                Loop::Plus => p.plus,
                Loop::Minus => p.minus,
            };
            (g, Some(summary))
        } else {
            (analysis::mu_map(&sys, l, &slice, nx, ny), None)
        };
        let elapsed_secs = started.elapsed().as_secs_f64();
        let fraction_s_plus = if let Some(f) = gpu_s_plus {
            f
        } else if l == Loop::Open && sys.auto_switching() {
            g.values.iter().filter(|v| **v + sys.c_bar() > 0.0).count() as f64
                / g.values.len() as f64
        } else {
            analysis::fractions(&analysis::h_map(&sys, &slice, nx, ny)).s_plus
        };
        if let Some(path) = &self.out {
            let bytes: Vec<u8> = g.values.iter().flat_map(|v| v.to_le_bytes()).collect();
            save(path, &bytes)?;
        }
        let range = g.finite_range();
        print_json(&Nominal {
            result: &MapSummary {
                nx,
                ny,
                min: range.map(|r| r.0),
                max: range.map(|r| r.1),
                fraction_s_plus,
                // A worst map's −∞ is "no sample on that side", not undefined.
                undefined: g
                    .values
                    .iter()
                    .filter(|v| v.is_nan() || (worst.is_none() && v.is_infinite()))
                    .count(),
                elapsed_secs,
                worst_over_hidden: worst,
                device,
            },
            nominal: NominalParams::of(&sys),
        })?;
        Ok(Exit::Success)
    }
}

/// The scenario's slice, on the region box's first two states (per the contract).
fn region_slice(sys: &System) -> Slice {
    let mut slice = Slice::from_system(sys);
    if sys.n >= 2 {
        slice.ax = 0;
        slice.ay = 1;
        slice.x = sys.scenario.range(0);
        slice.y = sys.scenario.range(1);
    }
    slice
}
