//! `render`: a scenario's views as PNG (wgpu offscreen) or SVG, with their data and the
//! manifest.

use std::path::PathBuf;

use clap::Args;

use crate::render::{Format, RenderOptions, parse_views, render_scenario};

use super::args::{PairArgs, ScenarioArgs, require};
use super::output::print_json;
use super::{CliError, Exit};

/// Arguments of `render`.
#[derive(Debug, Args)]
#[command(mut_arg("x0", |a| a.help("Initial state of x for the decay/phase views")))]
pub struct RenderArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Views: heatmap,phase,decay,conditions,certificate,time,params or all.
    #[arg(long, default_value = "all")]
    views: String,
    /// png (through wgpu) or svg (the same drawing as vector shapes and text).
    #[arg(long, value_enum, default_value_t = Format::Png)]
    format: Format,
    /// Width in logical points.
    #[arg(long, default_value_t = 900)]
    width: u32,
    /// Height in logical points.
    #[arg(long, default_value_t = 640)]
    height: u32,
    /// Pixels per point.
    #[arg(long, default_value_t = 1.0)]
    scale: f32,
    #[command(flatten)]
    pair: PairArgs,
}

impl RenderArgs {
    /// Renders and prints the manifest.
    pub fn run(&self) -> Result<Exit, CliError> {
        let sc = self.scenario.load()?;
        let views = parse_views(&self.views)?;
        let (x0, y0) = self.pair.starts(sc.n())?;
        let side = 64..=8192;
        require(
            side.contains(&self.width)
                && side.contains(&self.height)
                && self.scale > 0.0
                && self.scale <= 8.0,
            "--width/--height must be in 64..=8192 and --scale in (0, 8]",
        )?;
        let opts = RenderOptions {
            views,
            width: self.width,
            height: self.height,
            scale: self.scale,
            x0,
            y0,
            t_end: self.pair.t_end,
            format: self.format,
            ..Default::default()
        };
        print_json(&render_scenario(&sc, &self.out, &opts)?)?;
        Ok(Exit::Success)
    }
}
