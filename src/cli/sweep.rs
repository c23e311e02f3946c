//! `sweep`: the parameter plane. Two parameters (or one and c̄) divided into N×N cells,
//! each proved, refuted or left undecided over C_d × the cell, with its proved rate; one
//! shard of the plane (`--shard K/N`) or the shards joined (`--merge`).

use std::path::PathBuf;

use clap::Args;
use serde::{Deserialize, Serialize};

use crate::core::verify::certify::Verdict;
use crate::core::verify::sweep::{Sweep, SweepResult, SweepSpec, merge};

use super::args::{Format, load_scenario, require};
use super::output::{outln, print_json};
use super::{CliError, Exit, FileError};

/// Arguments of `sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// Scenario TOML file (not with --merge).
    scenario: Option<PathBuf>,
    /// The x axis: a parameter.
    #[arg(long)]
    x: Option<String>,
    /// The y axis: a parameter, or c_bar (the required rate).
    #[arg(long)]
    y: Option<String>,
    /// Cells per axis (N: the plane has N×N).
    #[arg(long, default_value_t = 16)]
    cells: usize,
    /// The x range lo,hi (default: the parameter's range in the scenario).
    #[arg(long = "x-range", allow_hyphen_values = true)]
    x_range: Option<String>,
    /// The y range lo,hi (default: the parameter's range; for c_bar [0, 2 c̄]).
    #[arg(long = "y-range", allow_hyphen_values = true)]
    y_range: Option<String>,
    /// Boxes of each cell's certificate.
    #[arg(long = "max-boxes", default_value_t = 4000)]
    max_boxes: usize,
    /// Decide only part K of N of the plane (row-major runs of cells), e.g. 2/4.
    #[arg(long)]
    shard: Option<String>,
    /// Join shard outputs (JSON files) into the plane, instead of sweeping.
    #[arg(long, num_args = 1.., conflicts_with_all = ["scenario", "shard"])]
    merge: Vec<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
}

/// A shard's output: the plane with the undecided part null, and which shard it is.
#[derive(Debug, Serialize, Deserialize)]
struct SweepJson {
    #[serde(flatten)]
    result: SweepResult,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    shard: Option<String>,
}

/// "lo,hi" as a range.
fn parse_range(s: &str, what: &str) -> Result<[f64; 2], CliError> {
    let v = super::args::parse_vector(s, 2, what)?;
    Ok([v[0], v[1]])
}

/// "K/N" with 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::Arg(format!("--shard `{s}`: use K/N with 1 ≤ K ≤ N, e.g. 2/4"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

impl SweepArgs {
    /// Sweeps (or merges); exit 0 when the plane is written.
    pub fn run(&self) -> Result<Exit, CliError> {
        if !self.merge.is_empty() {
            return self.merge_parts();
        }
        let path = self
            .scenario
            .as_ref()
            .ok_or_else(|| CliError::Arg("give a scenario (or --merge PARTS…)".into()))?;
        let (Some(x), Some(y)) = (&self.x, &self.y) else {
            return Err(CliError::Arg("give both --x and --y".into()));
        };
        require(self.max_boxes > 0, "--max-boxes must be at least 1")?;
        let sc = load_scenario(path)?;
        let mut spec = SweepSpec::new(x, y, self.cells);
        spec.x_range = self
            .x_range
            .as_deref()
            .map(|s| parse_range(s, "--x-range"))
            .transpose()?;
        spec.y_range = self
            .y_range
            .as_deref()
            .map(|s| parse_range(s, "--y-range"))
            .transpose()?;
        spec.certify.max_boxes = self.max_boxes;
        let mut sweep = Sweep::new(&sc, spec).map_err(|e| CliError::Sweep {
            path: path.clone(),
            source: Box::new(e),
        })?;
        let shard = self.shard.as_deref().map(parse_shard).transpose()?;
        if let Some((k, n)) = shard {
            sweep.shard(k, n);
        }
        sweep.run();
        let result = sweep.result();
        self.print(&result, shard.map(|(k, n)| format!("{k}/{n}")))?;
        Ok(Exit::Success)
    }

    fn merge_parts(&self) -> Result<Exit, CliError> {
        let mut parts = Vec::new();
        for p in &self.merge {
            let text = std::fs::read_to_string(p)
                .map_err(FileError::at("reading", p))
                .map_err(CliError::Read)?;
            let part: SweepJson = serde_json::from_str(&text)
                .map_err(|e| CliError::Arg(format!("{}: not a sweep's JSON: {e}", p.display())))?;
            parts.push(part.result);
        }
        let merged = merge(&parts).map_err(CliError::Arg)?;
        self.print(&merged, None)?;
        Ok(Exit::Success)
    }

    fn print(&self, r: &SweepResult, shard: Option<String>) -> Result<(), CliError> {
        match self.format {
            Format::Text => print_text(r),
            _ => Ok(print_json(&SweepJson {
                result: r.clone(),
                shard,
            })?),
        }
    }
}

/// The plane as characters (# certified, x counterexample, ? undecided, . not in this
/// shard), high y on top, and what it rests on.
fn print_text(r: &SweepResult) -> Result<(), CliError> {
    outln!(
        "parameter plane: {} in [{}, {}] (→) × {} in [{}, {}] (↑), {}×{} cells; # certified, x counterexample, ? undecided",
        r.x,
        r.x_range[0],
        r.x_range[1],
        r.y,
        r.y_range[0],
        r.y_range[1],
        r.cells,
        r.cells
    )?;
    for row in r.verdict.iter().rev() {
        let line: String = row
            .iter()
            .map(|v| match v {
                Some(Verdict::Certified) => '#',
                Some(Verdict::Counterexample) => 'x',
                Some(Verdict::Undecided) => '?',
                None => '.',
            })
            .collect();
        outln!("  {line}")?;
    }
    let count = |want: Verdict| {
        r.verdict
            .iter()
            .flatten()
            .filter(|v| **v == Some(want))
            .count()
    };
    outln!(
        "{} certified, {} counterexample, {} undecided",
        count(Verdict::Certified),
        count(Verdict::Counterexample),
        count(Verdict::Undecided)
    )?;
    let best = r
        .rate
        .iter()
        .flatten()
        .flatten()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if best.is_finite() {
        outln!("largest proved rate in a cell: {best:.6}")?;
    }
    outln!("note: {}", r.rate_tolerance)?;
    for n in &r.rests_on {
        outln!("note: {n}")?;
    }
    Ok(())
}
