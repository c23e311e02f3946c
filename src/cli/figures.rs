//! `figures`: every scenario of a folder rendered into its own folder, one adapter for all.

use std::path::PathBuf;

use clap::Args;

use crate::render::{Headless, RenderOptions, render_with};

use super::args::load_scenario;
use super::{CliError, Exit, FileError};

/// Arguments of `figures`.
#[derive(Debug, Args)]
pub struct FiguresArgs {
    /// Folder of scenario files.
    #[arg(long, default_value = "assets/scenarios")]
    scenarios: PathBuf,
    /// Output folder.
    #[arg(long, default_value = "figures")]
    out: PathBuf,
}

impl FiguresArgs {
    /// Renders `OUT/STEM/` for every `STEM.toml`.
    pub fn run(&self) -> Result<Exit, CliError> {
        let started = web_time::Instant::now();
        let entries = self.scenario_files()?;
        let mut renderer = Headless::new()?;
        for path in &entries {
            let sc = load_scenario(path)?;
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("scenario");
            let dir = self.out.join(stem);
            render_with(&mut renderer, &sc, &dir, &RenderOptions::default())?;
            eprintln!("rendered {} -> {}", path.display(), dir.display());
        }
        eprintln!(
            "figures: {} scenarios in {:.2} s",
            entries.len(),
            started.elapsed().as_secs_f64()
        );
        Ok(Exit::Success)
    }

    /// The folder's `.toml` files, sorted.
    fn scenario_files(&self) -> Result<Vec<PathBuf>, CliError> {
        let dir = std::fs::read_dir(&self.scenarios)
            .map_err(FileError::at("reading", &self.scenarios))
            .map_err(CliError::Read)?;
        let mut entries: Vec<PathBuf> = dir
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        entries.sort();
        Ok(entries)
    }
}
