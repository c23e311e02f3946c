//! Arguments several subcommands share (flattened into their `XArgs`), the value enums, and
//! the parsers of comma-separated vectors and grids.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use crate::core::model::measure::NormKind;
use crate::core::model::scenario::Scenario;
use crate::core::model::system::{Loop, System};

use super::{CliError, FileError};

/// The scenario file every subcommand but `figures` reads.
#[derive(Debug, Clone, Args)]
pub struct ScenarioArgs {
    /// Scenario TOML file.
    pub scenario: PathBuf,
}

impl ScenarioArgs {
    /// Reads and validates the scenario.
    pub fn load(&self) -> Result<Scenario, CliError> {
        load_scenario(&self.scenario)
    }

    /// Reads the scenario with `overrides` applied.
    pub fn load_with(&self, overrides: &Overrides) -> Result<Scenario, CliError> {
        let mut sc = self.load()?;
        overrides.apply(&mut sc)?;
        Ok(sc)
    }

    /// Compiles a scenario read from this file.
    pub fn compile(&self, sc: &Scenario) -> Result<System, CliError> {
        System::new(sc).map_err(|source| CliError::Scenario {
            path: self.scenario.clone(),
            source: Box::new(source),
        })
    }

    /// Reads the scenario, applies `overrides` and compiles it.
    pub fn system(&self, overrides: &Overrides) -> Result<System, CliError> {
        self.compile(&self.load_with(overrides)?)
    }

    /// Writes `sc` back into the scenario file (`--write`).
    pub fn write_back(&self, sc: &Scenario) -> Result<(), CliError> {
        save(&self.scenario, sc.to_toml().as_bytes())
    }
}

/// `--norm` and `--c-bar`: the scenario's norm (with its weights) and desired rate replaced.
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct Overrides {
    /// Norm override.
    #[arg(long)]
    pub norm: Option<NormArg>,
    /// Desired rate c̄ override.
    #[arg(long = "c-bar", allow_negative_numbers = true)]
    pub c_bar: Option<f64>,
}

impl Overrides {
    /// Only a norm override (the subcommands without `--c-bar`).
    pub fn norm(norm: Option<NormArg>) -> Self {
        Self { norm, c_bar: None }
    }

    /// Puts the overrides into the scenario's `[measure]`: what is compiled, and what
    /// `--write` writes back.
    pub fn apply(&self, sc: &mut Scenario) -> Result<(), CliError> {
        if let Some(k) = self.norm {
            sc.measure.norm = NormKind::from(k);
        }
        if let Some(c) = self.c_bar {
            if !c.is_finite() {
                return Err(CliError::Arg("--c-bar must be finite".into()));
            }
            sc.measure.c_bar = c;
        }
        Ok(())
    }
}

/// A pair's start and length: the trajectories to simulate, or the pair the views show.
#[derive(Debug, Clone, Args)]
pub struct PairArgs {
    /// Initial state of x (comma-separated).
    #[arg(long, allow_hyphen_values = true)]
    pub x0: Option<String>,
    /// Initial state of y.
    #[arg(long, allow_hyphen_values = true)]
    pub y0: Option<String>,
    /// Final time (s).
    #[arg(long = "t-end")]
    pub t_end: Option<f64>,
}

/// x₀ and y₀, each when given.
pub type Starts = (Option<Vec<f64>>, Option<Vec<f64>>);

impl PairArgs {
    /// `--x0` and `--y0` parsed for `n` states.
    pub fn starts(&self, n: usize) -> Result<Starts, CliError> {
        let parse =
            |s: &Option<String>, what| s.as_deref().map(|s| parse_vector(s, n, what)).transpose();
        Ok((parse(&self.x0, "--x0")?, parse(&self.y0, "--y0")?))
    }
}

/// Output format for reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Machine-readable JSON.
    Json,
    /// Human-readable text.
    Text,
    /// Comma-separated values (simulate only).
    Csv,
}

/// Norm override.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NormArg {
    /// μ1
    #[value(name = "1")]
    One,
    /// μ2
    #[value(name = "2")]
    Two,
    /// μ∞
    #[value(name = "inf")]
    Inf,
}

impl From<NormArg> for NormKind {
    fn from(n: NormArg) -> Self {
        match n {
            NormArg::One => NormKind::One,
            NormArg::Two => NormKind::Two,
            NormArg::Inf => NormKind::Inf,
        }
    }
}

/// Which loop's Jacobian a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LoopArg {
    /// ∂f/∂x
    Open,
    /// ∂F⁺/∂x
    Plus,
    /// ∂F⁻/∂x
    Minus,
}

impl From<LoopArg> for Loop {
    fn from(l: LoopArg) -> Self {
        match l {
            LoopArg::Open => Loop::Open,
            LoopArg::Plus => Loop::Plus,
            LoopArg::Minus => Loop::Minus,
        }
    }
}

/// Simulation method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModeArg {
    /// Event-driven Filippov solution.
    Filippov,
    /// Regularised system with boundary layer |H| < eps.
    Regularized,
}

/// Output format of `synthesize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SynthFormat {
    /// Human-readable text.
    Text,
    /// The whole result as JSON.
    Json,
    /// The `u_plus = [...]` line to paste into a scenario.
    Toml,
}

/// Effort objective of `synthesize`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveArg {
    /// Smallest max |u⁺| over S̄⁺ ∩ C_d.
    MaxAbs,
    /// Smallest Σ|θ|.
    SumAbs,
}

/// A controller language.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum LangArg {
    /// C99, <math.h> only.
    C,
    /// Python 3, math only.
    Python,
    /// Rust, std only.
    Rust,
}

impl From<LangArg> for crate::core::design::codegen::Lang {
    fn from(l: LangArg) -> Self {
        match l {
            LangArg::C => Self::C,
            LangArg::Python => Self::Python,
            LangArg::Rust => Self::Rust,
        }
    }
}

/// Reads and validates a scenario file.
pub fn load_scenario(path: &Path) -> Result<Scenario, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(FileError::at("reading", path))
        .map_err(CliError::Read)?;
    Scenario::from_toml(&text).map_err(|source| CliError::Scenario {
        path: path.to_path_buf(),
        source: Box::new(source),
    })
}

/// Writes a file named on the command line.
pub fn save(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    std::fs::write(path, bytes)
        .map_err(FileError::at("writing", path))
        .map_err(CliError::Save)
}

/// Parses "a,b,c" into exactly n finite numbers.
pub fn parse_vector(s: &str, n: usize, what: &str) -> Result<Vec<f64>, CliError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            let p = p.trim();
            p.parse::<f64>()
                .map_err(|_| CliError::Arg(format!("{what}: `{p}` is not a number")))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != n {
        return Err(CliError::Arg(format!(
            "{what} needs {n} comma-separated values (one per state), got {}",
            v.len()
        )));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(CliError::Arg(format!("{what}: {bad} is not finite")));
    }
    Ok(v)
}

/// Parses `NX,NY` (or one `N` for both).
pub fn parse_grid(s: &str) -> Result<(usize, usize), CliError> {
    let parse = |p: &str| {
        p.trim()
            .parse::<usize>()
            .map_err(|_| CliError::Arg(format!("--grid: `{p}` is not a whole number")))
    };
    let parts: Vec<&str> = s.split(',').collect();
    let (nx, ny) = match parts.as_slice() {
        [a] => (parse(a)?, parse(a)?),
        [a, b] => (parse(a)?, parse(b)?),
        _ => return Err(CliError::Arg("--grid takes NX,NY".into())),
    };
    if nx < 2 || ny < 2 || nx.saturating_mul(ny) > 64_000_000 {
        return Err(CliError::Arg(format!(
            "--grid {nx},{ny}: each side must be ≥ 2 and NX·NY ≤ 64e6"
        )));
    }
    Ok((nx, ny))
}

/// Fails with `message` unless `ok`.
pub fn require(ok: bool, message: &str) -> Result<(), CliError> {
    if ok {
        Ok(())
    } else {
        Err(CliError::Arg(message.into()))
    }
}
