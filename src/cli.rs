//! The command-line front end: arguments parsed into validated configs, errors printed once
//! with context, exit codes 0 (ok) / 1 (conditions fail) / 2 (bad input) / 3 (a trajectory
//! did not complete).

use std::io::Write;
use std::path::{Path, PathBuf};

/// `print!` that never panics: see [`write_stdout`].
macro_rules! out {
    ($($t:tt)*) => { write_stdout(format_args!($($t)*), false) };
}

/// `println!` that never panics: see [`write_stdout`].
macro_rules! outln {
    ($($t:tt)*) => { write_stdout(format_args!($($t)*), true) };
}

/// Exit code when standard output is a closed pipe (128 + SIGPIPE, as a shell reports it).
pub const EXIT_BROKEN_PIPE: u8 = 141;
/// Exit code when standard output cannot be written otherwise (a full disk): EX_IOERR.
pub const EXIT_OUTPUT_ERROR: u8 = 74;

/// Writes to standard output. A closed pipe (`… | head -1`) ends the process quietly with
/// [`EXIT_BROKEN_PIPE`]; any other write error (a full disk) is said once on stderr and
/// ends it with [`EXIT_OUTPUT_ERROR`] — never a panic.
fn write_stdout(args: std::fmt::Arguments<'_>, newline: bool) {
    let mut out = std::io::stdout().lock();
    let written = out
        .write_fmt(args)
        .and_then(|()| {
            if newline {
                out.write_all(b"\n")
            } else {
                Ok(())
            }
        })
        .and_then(|()| out.flush());
    if let Err(e) = written {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(EXIT_BROKEN_PIPE.into());
        }
        eprintln!("contraction-lab: error: writing to standard output: {e}");
        std::process::exit(EXIT_OUTPUT_ERROR.into());
    }
}
use std::process::ExitCode;

use anyhow::{Context, anyhow, bail};
use clap::{Parser, Subcommand, ValueEnum};

use crate::core::analysis::{self, Slice};
use crate::core::model::measure::NormKind;
use crate::core::model::scenario::Scenario;
use crate::core::model::system::{Loop, System};
use crate::core::sim::{self, Method, SimOptions, TerminationKind, Trajectory};
use crate::core::{design::synthesis, verify::certify, verify::invariance};

/// contraction-lab: see where a system contracts, and design a switching controller that makes it
/// contract everywhere (di Bernardo & Fiore).
#[derive(Debug, Parser)]
#[command(name = "contraction-lab", version, about)]
pub struct Cli {
    /// What to do (no subcommand: open the playground window).
    #[command(subcommand)]
    pub command: Option<Command>,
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

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Check the three conditions of Theorem 3 over C_d.
    Check {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Norm override (keeps the scenario's weights).
        #[arg(long)]
        norm: Option<NormArg>,
        /// Desired rate c̄ override.
        #[arg(long = "c-bar", allow_negative_numbers = true)]
        c_bar: Option<f64>,
        /// Grid points per axis.
        #[arg(long, default_value_t = 201)]
        grid: usize,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// μ, H, region and Jacobians at one point.
    Measure {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// The point, comma-separated.
        #[arg(long, allow_hyphen_values = true)]
        at: String,
        /// Norm override.
        #[arg(long)]
        norm: Option<NormArg>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
    },
    /// A μ map over the region box as little-endian f64 values.
    Map {
        /// Scenario TOML file.
        scenario: PathBuf,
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
    },
    /// Print the symbolic Jacobians.
    Jacobian {
        /// Scenario TOML file.
        scenario: PathBuf,
    },
    /// Simulate trajectories (Filippov or regularised).
    Simulate {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Initial state of x (comma-separated).
        #[arg(long, allow_hyphen_values = true)]
        x0: Option<String>,
        /// Initial state of y.
        #[arg(long, allow_hyphen_values = true)]
        y0: Option<String>,
        /// Final time (s).
        #[arg(long = "t-end")]
        t_end: Option<f64>,
        /// Output spacing (s).
        #[arg(long)]
        dt: Option<f64>,
        /// Relative tolerance.
        #[arg(long)]
        rtol: Option<f64>,
        /// Absolute tolerance.
        #[arg(long)]
        atol: Option<f64>,
        /// Simulate the open loop (u = 0) instead.
        #[arg(long = "open-loop")]
        open_loop: bool,
        /// Filippov or regularised.
        #[arg(long, value_enum, default_value_t = ModeArg::Filippov)]
        mode: ModeArg,
        /// Boundary-layer half width for the regularised mode.
        #[arg(long, default_value_t = 1e-3)]
        eps: f64,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Json)]
        format: Format,
    },
    /// Render the views to PNG headless (wgpu offscreen).
    Render {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Views: heatmap,phase,decay,conditions,certificate,time or all.
        #[arg(long, default_value = "all")]
        views: String,
        /// png (through wgpu) or svg (the same drawing as vector shapes and text).
        #[arg(long, value_enum, default_value_t = crate::render::Format::Png)]
        format: crate::render::Format,
        /// Width in logical points.
        #[arg(long, default_value_t = 900)]
        width: u32,
        /// Height in logical points.
        #[arg(long, default_value_t = 640)]
        height: u32,
        /// Pixels per point.
        #[arg(long, default_value_t = 1.0)]
        scale: f32,
        /// Initial state of x for the decay/phase views.
        #[arg(long, allow_hyphen_values = true)]
        x0: Option<String>,
        /// Initial state of y.
        #[arg(long, allow_hyphen_values = true)]
        y0: Option<String>,
        /// Final time (s).
        #[arg(long = "t-end")]
        t_end: Option<f64>,
    },
    /// Design u⁺ = Σ θ_k φ_k by linear programming (μ1/μ∞), check it on a finer grid and
    /// certify it; exit 0 when the law holds on the grid, 1 when no law was found.
    Synthesize {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// `monomials:D` or comma-separated functions of the states, e.g. `x2, x2^2`.
        #[arg(long, default_value = "monomials:2")]
        basis: String,
        /// Effort to minimise.
        #[arg(long, value_enum, default_value_t = ObjectiveArg::MaxAbs)]
        objective: ObjectiveArg,
        /// Points per axis of the first LP grid (refined where the check grid fails).
        #[arg(long, default_value_t = 21)]
        grid: usize,
        /// Points per axis of the check grid.
        #[arg(long = "verify-grid", default_value_t = 201)]
        verify_grid: usize,
        /// Norm override (1 or inf).
        #[arg(long)]
        norm: Option<NormArg>,
        /// Desired rate c̄ override.
        #[arg(long = "c-bar", allow_negative_numbers = true)]
        c_bar: Option<f64>,
        /// Design for μ(∂F⁺/∂x) ≤ −c̄ − margin on the LP's points (≥ 0).
        #[arg(long, default_value_t = 0.0)]
        margin: f64,
        /// Skip the interval certificate.
        #[arg(long = "no-certify")]
        no_certify: bool,
        /// Write the law into the scenario file's u_plus.
        #[arg(long)]
        write: bool,
        /// Output format.
        #[arg(long, value_enum, default_value_t = SynthFormat::Text)]
        format: SynthFormat,
    },
    /// Write the switched law u(x) as a self-contained controller in C, Python or Rust
    /// (the certificate's verdict and the date in its header).
    Export {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Target language.
        #[arg(long, value_enum)]
        lang: LangArg,
        /// Output file (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The function's name.
        #[arg(long, default_value = "controller")]
        name: String,
        /// The regularised law with boundary layer |H| < EPS instead of the switch.
        #[arg(long)]
        regularized: Option<f64>,
        /// Time budget of the certificate whose verdict goes into the header (s).
        #[arg(long = "certify-secs", default_value_t = 5.0)]
        certify_secs: f64,
        /// Do not certify (the header says so).
        #[arg(long = "no-certify")]
        no_certify: bool,
    },
    /// Write the design report: one self-contained HTML file (figures embedded) with the
    /// system, the conditions, the certificate, the pairs, the margins and the controller.
    Report {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Output folder (report.html goes there).
        #[arg(long)]
        out: PathBuf,
        /// Time budget of the certificate (s).
        #[arg(long = "certify-secs", default_value_t = 5.0)]
        certify_secs: f64,
    },
    /// Robustness margins: the disturbance tube of `[disturbance]` checked on the disturbed
    /// pair, and the rate proved under measurement errors of H. Exit 0 inside the tube (or
    /// no disturbance), 1 outside.
    Robust {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Rate to keep under measurement error (default: c̄/2).
        #[arg(long)]
        rate: Option<f64>,
        /// Boxes per branch-and-bound.
        #[arg(long = "max-boxes", default_value_t = 3000)]
        max_boxes: usize,
    },
    /// Prove the three conditions on all of C_d by interval branch-and-bound; exit 0
    /// certified, 1 counterexample, 3 undecided.
    Certify {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Certify the rate c̄ − δ (and condition 3 to δ).
        #[arg(long, default_value_t = 1e-6)]
        delta: f64,
        /// Maximum bisection depth.
        #[arg(long, default_value_t = 48)]
        depth: u32,
        /// Time budget in seconds.
        #[arg(long = "time-limit", default_value_t = 10.0)]
        time_limit: f64,
        /// Norm override.
        #[arg(long)]
        norm: Option<NormArg>,
        /// Desired rate c̄ override.
        #[arg(long = "c-bar", allow_negative_numbers = true)]
        c_bar: Option<f64>,
        /// Include every leaf box in the JSON.
        #[arg(long = "with-boxes")]
        with_boxes: bool,
        /// Keep going after a counterexample (maps every failing region within the budget).
        #[arg(long)]
        exhaustive: bool,
        /// Instead of C_d, find the largest certified box centred here (comma-separated),
        /// scaled from C_d's half sides, and check that it is forward invariant.
        #[arg(long, allow_hyphen_values = true)]
        around: Option<String>,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Search diagonal weights W for μ1/μ∞ that enlarge the open loop's contraction region
    /// in C_d; prints the area gained (`--write` puts the weights into the scenario).
    Weights {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Norm override (1 or inf).
        #[arg(long)]
        norm: Option<NormArg>,
        /// Points per axis.
        #[arg(long, default_value_t = 101)]
        grid: usize,
        /// Write `[measure] weights` into the scenario file.
        #[arg(long)]
        write: bool,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Search a metric P (n = 2) for the 2-norm |x|_P with the scenario's u±, maximising the
    /// rate (second-order cones); `--write` puts P into `[measure] metric`.
    Metric {
        /// Scenario TOML file.
        scenario: PathBuf,
        /// Points per axis.
        #[arg(long, default_value_t = 41)]
        grid: usize,
        /// Write the metric into the scenario file.
        #[arg(long)]
        write: bool,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Render every scenario in a folder (default assets/scenarios) into figures/.
    Figures {
        /// Folder of scenario files.
        #[arg(long, default_value = "assets/scenarios")]
        scenarios: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "figures")]
        out: PathBuf,
    },
}

/// The `robust` command: the tube on the scenario's first pair and the measurement margin.
fn robust_cmd(scenario: &Path, rate: Option<f64>, max_boxes: usize) -> Result<u8, CliError> {
    let sc = load_scenario(scenario).map_err(bad_input)?;
    let sys = std::sync::Arc::new(System::new(&sc).map_err(|e| bad_input(e.into()))?);
    let required = rate.unwrap_or(0.5 * sys.c_bar);
    if !(required.is_finite() && required > 0.0) || max_boxes == 0 {
        return Err(bad_input(anyhow!(
            "--rate must be positive and --max-boxes at least 1"
        )));
    }
    let margin = crate::core::verify::robust::measurement_margin(&sys, required, max_boxes)
        .map_err(|e| bad_input(e.into()))?;
    let pair = sc.pairs.first();
    let disturbed = match pair {
        Some(p) => crate::ui::simulate_pair(&sys, [&p.x0, &p.y0], p.t_end, false).disturbed,
        None => None,
    };
    // The tube is a promise only where the conditions are proved.
    let promised = disturbed.is_some()
        && certify::certify(
            &sys,
            &certify::CertifyOptions {
                time_limit_secs: 5.0,
                ..Default::default()
            },
        )
        .is_ok_and(|c| c.verdict == certify::Verdict::Certified);
    let tube = disturbed.as_ref().map(|d| {
        serde_json::json!({
            "promised": promised,
            "bound": d.bound,
            "gain_bound": d.gain,
            "rate": d.rate,
            "tube_radius": d.bound * d.gain / d.rate,
            "inside": d.outside_at.is_none(),
            "outside_at": d.outside_at,
            "left_cd_at": d.left_cd_at,
            "samples": d.tube.len(),
        })
    });
    print_json(&serde_json::json!({
        "scenario": sc.name,
        "disturbance": tube,
        "measurement_margin": margin,
    }));
    Ok(match &disturbed {
        Some(d) if d.outside_at.is_some() => 1,
        _ => 0,
    })
}

/// A controller language.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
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

/// An error with the exit code it maps to.
#[derive(Debug)]
pub struct CliError {
    /// Exit code.
    pub code: u8,
    /// The error with its context chain.
    pub error: anyhow::Error,
}

fn bad_input(e: anyhow::Error) -> CliError {
    CliError { code: 2, error: e }
}

/// Runs a parsed command. `Ok(code)` is the process exit code.
pub fn run(cmd: Command) -> Result<u8, CliError> {
    match cmd {
        Command::Check {
            scenario,
            norm,
            c_bar,
            grid,
            format,
        } => {
            let sys = load_system(&scenario, norm, c_bar).map_err(bad_input)?;
            if !(2..=4001).contains(&grid) {
                return Err(bad_input(anyhow!(
                    "--grid must be between 2 and 4001, got {grid}"
                )));
            }
            let report = analysis::check_conditions(&sys, grid);
            match format {
                Format::Json | Format::Csv => print_json(&report),
                Format::Text => print_check_text(&sys, &report),
            }
            Ok(if report.holds { 0 } else { 1 })
        }
        Command::Measure {
            scenario,
            at,
            norm,
            format,
        } => {
            let sys = load_system(&scenario, norm, None).map_err(bad_input)?;
            let x = parse_vector(&at, sys.n, "--at").map_err(bad_input)?;
            let r = analysis::measure_at(&sys, &x);
            match format {
                Format::Text => {
                    outln!(
                        "point {:?}: μ_{} open loop {:.6}, F⁺ {:.6}, F⁻ {:.6}; H = {:.6} ({:?})",
                        r.point,
                        r.norm,
                        r.mu_open_loop,
                        r.mu_plus,
                        r.mu_minus,
                        r.h,
                        r.region
                    );
                }
                _ => print_json(&r),
            }
            Ok(0)
        }
        Command::Map {
            scenario,
            grid,
            norm,
            loop_,
            out,
        } => {
            let sys = load_system(&scenario, norm, None).map_err(bad_input)?;
            let (nx, ny) = parse_grid(&grid).map_err(bad_input)?;
            let l = match loop_ {
                LoopArg::Open => Loop::Open,
                LoopArg::Plus => Loop::Plus,
                LoopArg::Minus => Loop::Minus,
            };
            let mut slice = Slice::from_system(&sys);
            // The region box's first two states, per the contract.
            if sys.n >= 2 {
                slice.ax = 0;
                slice.ay = 1;
                slice.x = sys.scenario.range(0);
                slice.y = sys.scenario.range(1);
            }
            let started = web_time::Instant::now();
            let g = analysis::mu_map(&sys, l, &slice, nx, ny);
            let elapsed = started.elapsed().as_secs_f64();
            let fraction = if l == Loop::Open && sys.auto_switching() {
                g.values.iter().filter(|v| **v + sys.c_bar > 0.0).count() as f64
                    / g.values.len() as f64
            } else {
                analysis::fractions(&analysis::h_map(&sys, &slice, nx, ny)).s_plus
            };
            if let Some(path) = out {
                let mut bytes = Vec::with_capacity(g.values.len() * 8);
                for v in &g.values {
                    bytes.extend_from_slice(&v.to_le_bytes());
                }
                std::fs::write(&path, bytes)
                    .with_context(|| format!("writing {}", path.display()))
                    .map_err(bad_input)?;
            }
            let (min, max) = g.finite_range().unwrap_or((f64::NAN, f64::NAN));
            let undefined = g.values.iter().filter(|v| !v.is_finite()).count();
            print_json(&serde_json::json!({
                "nx": nx, "ny": ny, "min": finite_or_null(min), "max": finite_or_null(max),
                "fraction_s_plus": fraction, "undefined": undefined, "elapsed_secs": elapsed,
            }));
            Ok(0)
        }
        Command::Jacobian { scenario } => {
            let sys = load_system(&scenario, None, None).map_err(bad_input)?;
            print_jacobians(&sys);
            Ok(0)
        }
        Command::Simulate {
            scenario,
            x0,
            y0,
            t_end,
            dt,
            rtol,
            atol,
            open_loop,
            mode,
            eps,
            format,
        } => {
            let sys = load_system(&scenario, None, None).map_err(bad_input)?;
            let cfg = SimConfig::new(&sys, x0, y0, t_end, dt, rtol, atol, open_loop, mode, eps)
                .map_err(bad_input)?;
            simulate_cmd(&sys, &cfg, format)
        }
        Command::Render {
            scenario,
            out,
            views,
            format,
            width,
            height,
            scale,
            x0,
            y0,
            t_end,
        } => {
            let sc = load_scenario(&scenario).map_err(bad_input)?;
            let views = crate::render::parse_views(&views).map_err(|e| bad_input(e.into()))?;
            let n = sc.n();
            let x0 = x0
                .map(|s| parse_vector(&s, n, "--x0"))
                .transpose()
                .map_err(bad_input)?;
            let y0 = y0
                .map(|s| parse_vector(&s, n, "--y0"))
                .transpose()
                .map_err(bad_input)?;
            if !(width >= 64
                && height >= 64
                && width <= 8192
                && height <= 8192
                && scale > 0.0
                && scale <= 8.0)
            {
                return Err(bad_input(anyhow!(
                    "--width/--height must be in 64..=8192 and --scale in (0, 8]"
                )));
            }
            let opts = crate::render::RenderOptions {
                views,
                width,
                height,
                scale,
                x0,
                y0,
                t_end,
                format,
                ..Default::default()
            };
            let manifest = crate::render::render_scenario(&sc, &out, &opts)
                .map_err(|e| bad_input(e.into()))?;
            print_json(&manifest);
            Ok(0)
        }
        Command::Synthesize {
            scenario,
            basis,
            objective,
            grid,
            verify_grid,
            norm,
            c_bar,
            margin,
            no_certify,
            write,
            format,
        } => {
            let mut sc = load_scenario(&scenario).map_err(bad_input)?;
            if let Some(k) = norm {
                sc.measure.norm = NormKind::from(k).as_str().to_string();
            }
            if let Some(c) = c_bar {
                if !c.is_finite() {
                    return Err(bad_input(anyhow!("--c-bar must be finite")));
                }
                sc.measure.c_bar = c;
            }
            let basis =
                synthesis::Basis::parse(&basis).map_err(|e| bad_input(anyhow!("--basis: {e}")))?;
            if !(2..=2001).contains(&grid) || !(2..=4001).contains(&verify_grid) {
                return Err(bad_input(anyhow!(
                    "--grid must be in 2..=2001 and --verify-grid in 2..=4001"
                )));
            }
            let opts = synthesis::SynthesisOptions {
                basis,
                objective: match objective {
                    ObjectiveArg::MaxAbs => synthesis::Objective::MaxAbs,
                    ObjectiveArg::SumAbs => synthesis::Objective::SumAbs,
                },
                grid,
                verify_grid,
                margin,
                certify: (!no_certify).then(|| certify::CertifyOptions {
                    time_limit_secs: 5.0,
                    ..Default::default()
                }),
                ..Default::default()
            };
            let result = match synthesis::synthesize(&sc, &opts) {
                Ok(r) => r,
                Err(
                    e @ (synthesis::SynthesisError::Infeasible { .. }
                    | synthesis::SynthesisError::Solver(_)),
                ) => {
                    return Err(CliError {
                        code: 1,
                        error: anyhow!(e).context(format!("synthesizing {}", scenario.display())),
                    });
                }
                Err(e) => {
                    return Err(bad_input(
                        anyhow!(e).context(format!("in {}", scenario.display())),
                    ));
                }
            };
            match format {
                SynthFormat::Json => print_json(&SynthesisJson::from(&result)),
                SynthFormat::Toml => {
                    let line = toml::to_string(&UPlusToml {
                        u_plus: result.u_plus.clone(),
                    })
                    .unwrap_or_default();
                    out!("{line}");
                }
                SynthFormat::Text => print_synthesis_text(&result),
            }
            if write {
                let updated = synthesis::with_u_plus(&sc, &result.u_plus);
                std::fs::write(&scenario, updated.to_toml())
                    .with_context(|| format!("writing {}", scenario.display()))
                    .map_err(bad_input)?;
                eprintln!(
                    "wrote u_plus = {:?} to {}",
                    result.u_plus,
                    scenario.display()
                );
            }
            Ok(if result.holds { 0 } else { 1 })
        }
        Command::Export {
            scenario,
            lang,
            out,
            name,
            regularized,
            certify_secs,
            no_certify,
        } => {
            let sc = load_scenario(&scenario).map_err(bad_input)?;
            let sys = System::new(&sc).map_err(|e| bad_input(e.into()))?;
            let verdict = if no_certify {
                "certificate: not run (--no-certify)".to_string()
            } else {
                let opts = certify::CertifyOptions {
                    time_limit_secs: certify_secs.max(0.01),
                    ..Default::default()
                };
                match certify::certify(&sys, &opts) {
                    Ok(c) => crate::core::design::codegen::certificate_note(&c),
                    Err(e) => format!("certificate: could not run ({e})"),
                }
            };
            let opts = crate::core::design::codegen::ControllerOptions {
                name,
                regularized_eps: regularized,
                notes: crate::core::design::codegen::dated_notes(verdict),
            };
            let code = crate::core::design::codegen::controller(&sc, lang.into(), &opts)
                .map_err(|e| bad_input(e.into()))?;
            match out {
                Some(path) => {
                    std::fs::write(&path, &code)
                        .with_context(|| format!("writing {}", path.display()))
                        .map_err(|e| CliError { code: 74, error: e })?;
                    eprintln!("wrote {}", path.display());
                }
                None => out!("{code}"),
            }
            Ok(0)
        }
        Command::Report {
            scenario,
            out,
            certify_secs,
        } => {
            let sc = load_scenario(&scenario).map_err(bad_input)?;
            System::new(&sc).map_err(|e| bad_input(e.into()))?;
            if !(certify_secs.is_finite() && certify_secs > 0.0) {
                return Err(bad_input(anyhow!(
                    "--certify-secs must be a positive number of seconds"
                )));
            }
            let mut pg = crate::ui::Playground::with_scenario(&sc);
            pg.poll(&crate::ui::Synchronous);
            let budget = crate::ui::report::ReportBudget {
                certify_secs,
                ..Default::default()
            };
            let html =
                crate::ui::report::html(&mut pg, budget).map_err(|e| bad_input(anyhow!(e)))?;
            std::fs::create_dir_all(&out)
                .with_context(|| format!("creating {}", out.display()))
                .map_err(|e| CliError { code: 74, error: e })?;
            let file = out.join("report.html");
            std::fs::write(&file, &html)
                .with_context(|| format!("writing {}", file.display()))
                .map_err(|e| CliError { code: 74, error: e })?;
            print_json(&serde_json::json!({
                "report": file.display().to_string(),
                "bytes": html.len(),
                "figures": html.matches("<img ").count(),
            }));
            Ok(0)
        }
        Command::Robust {
            scenario,
            rate,
            max_boxes,
        } => robust_cmd(&scenario, rate, max_boxes),
        Command::Certify {
            scenario,
            delta,
            depth,
            time_limit,
            norm,
            c_bar,
            with_boxes,
            exhaustive,
            around,
            format,
        } => {
            let sys = load_system(&scenario, norm, c_bar).map_err(bad_input)?;
            if !(time_limit.is_finite() && time_limit > 0.0) {
                return Err(bad_input(anyhow!(
                    "--time-limit must be a positive number of seconds"
                )));
            }
            let opts = certify::CertifyOptions {
                delta,
                max_depth: depth,
                time_limit_secs: time_limit,
                stop_at_counterexample: !exhaustive,
                ..Default::default()
            };
            if let Some(p) = around {
                let p = parse_vector(&p, sys.n, "--around").map_err(bad_input)?;
                let found = invariance::largest_box(std::sync::Arc::new(sys), &p, 4.0, opts)
                    .context("growing a certified box")
                    .map_err(bad_input)?;
                let inv = found.invariance.as_ref();
                match format {
                    Format::Text => {
                        if found.region.is_empty() {
                            outln!("no box around {p:?} could be certified");
                        } else {
                            outln!(
                                "largest certified box around {p:?}: {:?} (scale {:.4} of C_d's half sides, {} tries, {:.2} s)",
                                found.region,
                                found.scale,
                                found.tries,
                                found.elapsed_secs
                            );
                        }
                        if let Some(inv) = inv {
                            print_invariance_text(inv);
                        }
                    }
                    _ => print_json(&found),
                }
                return Ok(if found.region.is_empty() { 1 } else { 0 });
            }
            let cert = certify::certify(&sys, &opts)
                .with_context(|| format!("certifying {}", scenario.display()))
                .map_err(bad_input)?;
            let region = sys.scenario.region_box();
            let inv =
                invariance::check_invariance(&sys, &region, depth.min(30), time_limit.min(5.0))
                    .map_err(|e| bad_input(anyhow!(e)))?;
            match format {
                Format::Text => {
                    print_certificate_text(&sys, &cert);
                    print_invariance_text(&inv);
                }
                _ => {
                    let mut v = certificate_json(&sys, &cert, delta, with_boxes);
                    v["forward_invariant"] = serde_json::to_value(&inv).unwrap_or_default();
                    print_json(&v);
                }
            }
            Ok(match cert.verdict {
                certify::Verdict::Certified => 0,
                certify::Verdict::Counterexample => 1,
                certify::Verdict::Undecided => 3,
            })
        }
        Command::Weights {
            scenario,
            norm,
            grid,
            write,
            format,
        } => {
            let sys = load_system(&scenario, norm, None).map_err(bad_input)?;
            if !(2..=2001).contains(&grid) {
                return Err(bad_input(anyhow!("--grid must be in 2..=2001")));
            }
            let r = crate::core::design::weights::search_weights(&sys, grid)
                .map_err(|e| bad_input(anyhow!(e)))?;
            match format {
                Format::Text => outln!(
                    "weights {:?}: contracting fraction of C_d {:.4} -> {:.4}, area gained {:.6} ({} points, {} evaluations)",
                    r.weights,
                    r.fraction_before,
                    r.fraction_after,
                    r.area_gained,
                    r.points,
                    r.evaluations
                ),
                _ => print_json(&r),
            }
            if write {
                let mut sc = sys.scenario.clone();
                sc.measure.norm = sys.norm.kind.as_str().into();
                sc.measure.weights = Some(r.weights.clone());
                sc.measure.metric = None;
                std::fs::write(&scenario, sc.to_toml())
                    .with_context(|| format!("writing {}", scenario.display()))
                    .map_err(bad_input)?;
            }
            Ok(0)
        }
        Command::Metric {
            scenario,
            grid,
            write,
            format,
        } => {
            let sc = load_scenario(&scenario).map_err(bad_input)?;
            let r = match crate::core::design::metric::search_metric(&sc, grid) {
                Ok(r) => r,
                Err(e @ crate::core::design::metric::MetricError::Infeasible(_)) => {
                    return Err(CliError {
                        code: 1,
                        error: anyhow!(e),
                    });
                }
                Err(e) => return Err(bad_input(anyhow!(e))),
            };
            match format {
                Format::Text => outln!(
                    "P = {:?}: rate {:.6} on the samples (κ = {:.3}, {:?} S+/S-/Σ points, {} round(s)); check with this metric: {}",
                    r.p,
                    r.rate,
                    r.condition,
                    r.points,
                    r.rounds,
                    if r.check.holds {
                        "all three conditions hold"
                    } else {
                        "FAILS"
                    }
                ),
                _ => print_json(&r),
            }
            if write {
                let mut sc = sc.clone();
                sc.measure.norm = "2".into();
                sc.measure.weights = None;
                sc.measure.metric = Some(r.p.iter().map(|row| row.to_vec()).collect());
                std::fs::write(&scenario, sc.to_toml())
                    .with_context(|| format!("writing {}", scenario.display()))
                    .map_err(bad_input)?;
            }
            Ok(if r.check.holds { 0 } else { 1 })
        }
        Command::Figures { scenarios, out } => {
            let started = web_time::Instant::now();
            let mut entries: Vec<PathBuf> = std::fs::read_dir(&scenarios)
                .with_context(|| format!("reading {}", scenarios.display()))
                .map_err(bad_input)?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect();
            entries.sort();
            let mut renderer = crate::render::Headless::new().map_err(|e| bad_input(e.into()))?;
            for path in &entries {
                let sc = load_scenario(path).map_err(bad_input)?;
                let stem = path
                    .file_stem()
                    .and_then(|s| s.to_str())
                    .unwrap_or("scenario");
                let dir = out.join(stem);
                let opts = crate::render::RenderOptions::default();
                crate::render::render_with(&mut renderer, &sc, &dir, &opts)
                    .map_err(|e| bad_input(e.into()))?;
                eprintln!("rendered {} -> {}", path.display(), dir.display());
            }
            eprintln!(
                "figures: {} scenarios in {:.2} s",
                entries.len(),
                started.elapsed().as_secs_f64()
            );
            Ok(0)
        }
    }
}

#[derive(serde::Serialize)]
struct UPlusToml {
    u_plus: Vec<String>,
}

/// What `synthesize --format json` prints: the law, the check, the certificate summary.
#[derive(serde::Serialize)]
struct SynthesisJson<'a> {
    u_plus: &'a [String],
    basis: &'a [String],
    theta: &'a [Vec<f64>],
    objective: &'static str,
    effort: f64,
    rounds: usize,
    constraint_points: usize,
    sigma_points: usize,
    holds: bool,
    holds_on_grid: bool,
    check: &'a analysis::ConditionsReport,
    certificate: Option<serde_json::Value>,
    warnings: &'a [String],
}

impl<'a> From<&'a synthesis::Synthesis> for SynthesisJson<'a> {
    fn from(s: &'a synthesis::Synthesis) -> Self {
        Self {
            u_plus: &s.u_plus,
            basis: &s.basis,
            theta: &s.theta,
            objective: s.objective.as_str(),
            effort: s.effort,
            rounds: s.rounds,
            constraint_points: s.constraint_points,
            sigma_points: s.sigma_points,
            holds: s.holds,
            holds_on_grid: s.check.holds,
            check: &s.check,
            certificate: s.certificate.as_ref().map(|c| {
                serde_json::json!({
                    "verdict": c.verdict.as_str(),
                    "counterexample": c.counterexample.as_ref().map(|x| x.x.clone()),
                    "boxes": {"certified": c.certified, "undecided": c.undecided},
                    "rate": c.rate,
                    "elapsed_secs": c.elapsed_secs,
                })
            }),
            warnings: &s.warnings,
        }
    }
}

fn print_synthesis_text(s: &synthesis::Synthesis) {
    for (j, u) in s.u_plus.iter().enumerate() {
        outln!("u_plus[{}] = {u}", j + 1);
    }
    outln!(
        "effort ({}): {:.6}; {} constraint points ({} on Σ), {} round(s)",
        s.objective.as_str(),
        s.effort,
        s.constraint_points,
        s.sigma_points,
        s.rounds
    );
    outln!(
        "check on a {}-point grid: {}",
        s.check.grid,
        if s.check.holds {
            "all three conditions hold"
        } else {
            "FAILS"
        }
    );
    if let Some(c) = &s.certificate {
        outln!(
            "certificate at rate {}: {} ({} certified, {} undecided boxes, {:.3} s)",
            c.rate,
            c.verdict.as_str(),
            c.certified,
            c.undecided,
            c.elapsed_secs
        );
    }
    outln!(
        "{}",
        if s.holds && s.certificate.is_none() {
            "the law holds on the check grid (no certificate was asked for)"
        } else if s.holds {
            "the law holds (the check grid and the certificate agree)"
        } else {
            "the law is NOT reported as holding (see the check and the certificate)"
        }
    );
    for w in &s.warnings {
        outln!("warning: {w}");
    }
}

fn certificate_json(
    sys: &System,
    c: &certify::Certificate,
    delta: f64,
    with_boxes: bool,
) -> serde_json::Value {
    let mut v = serde_json::json!({
        "verdict": c.verdict.as_str(),
        "counterexample": c.counterexample.as_ref().map(|x| x.x.clone()),
        "counterexample_condition": c.counterexample.as_ref().map(|x| x.condition),
        "counterexample_mu_lower": c.counterexample.as_ref().map(|x| x.mu_lower),
        "boxes": {
            "certified": c.certified,
            "undecided": c.undecided,
            "counterexample": c.counterexample_boxes,
        },
        "elapsed_secs": c.elapsed_secs,
        "rate": c.rate,
        "c_bar": sys.c_bar,
        "delta": delta,
        "norm": sys.norm.kind.as_str(),
        "evaluated": c.evaluated,
        "max_depth_reached": c.max_depth_reached,
        "certified_fraction": c.certified_fraction,
        "budget_exhausted": c.budget_exhausted,
        "region": sys.scenario.region_box(),
        "notes": c.notes,
    });
    if with_boxes {
        v["leaves"] = serde_json::to_value(&c.boxes).unwrap_or_default();
    }
    v
}

fn print_invariance_text(inv: &invariance::Invariance) {
    match (&inv.verdict, &inv.outward) {
        (certify::Verdict::Certified, _) => {
            outln!("forward invariant: the field points inward on every face")
        }
        (_, Some(o)) => outln!(
            "NOT forward invariant: on the {} face of {} at {:?} the field points out (F = [{:.4}, {:.4}])",
            o.side,
            o.state,
            o.x,
            o.f_i[0],
            o.f_i[1]
        ),
        _ => outln!("forward invariance undecided within the budget"),
    }
    if !inv.fixed_states.is_empty() {
        outln!("(on the slice: {} held fixed)", inv.fixed_states.join(", "));
    }
}

fn print_certificate_text(sys: &System, c: &certify::Certificate) {
    let region: Vec<String> = sys
        .scenario
        .region_box()
        .iter()
        .zip(&sys.scenario.states)
        .map(|(r, s)| format!("{s} ∈ [{}, {}]", r[0], r[1]))
        .collect();
    outln!(
        "{} on {} at rate {} (c̄ = {}, μ{})",
        c.verdict.as_str(),
        region.join(" × "),
        c.rate,
        sys.c_bar,
        sys.norm.kind.as_str()
    );
    if let Some(x) = &c.counterexample {
        outln!(
            "counterexample: condition {} fails at {:?}: μ ≥ {:.6} > {:.6}",
            x.condition,
            x.x,
            x.mu_lower,
            x.limit
        );
    }
    outln!(
        "boxes: {} certified, {} undecided, {} with a counterexample; {} evaluated, depth {}, {:.3} s{}",
        c.certified,
        c.undecided,
        c.counterexample_boxes,
        c.evaluated,
        c.max_depth_reached,
        c.elapsed_secs,
        if c.budget_exhausted {
            " (budget spent)"
        } else {
            ""
        }
    );
    for n in &c.notes {
        outln!("note: {n}");
    }
}

fn finite_or_null(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// Reads and validates a scenario file.
pub fn load_scenario(path: &Path) -> anyhow::Result<Scenario> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    Scenario::from_toml(&text).with_context(|| format!("in {}", path.display()))
}

/// Reads a scenario and compiles it, applying overrides.
pub fn load_system(
    path: &Path,
    norm: Option<NormArg>,
    c_bar: Option<f64>,
) -> anyhow::Result<System> {
    let sc = load_scenario(path)?;
    let mut sys = System::new(&sc).with_context(|| format!("in {}", path.display()))?;
    if let Some(k) = norm {
        sys.norm = sc
            .norm_of_kind(k.into())
            .with_context(|| format!("in {}", path.display()))?;
    }
    if let Some(c) = c_bar {
        if !c.is_finite() {
            bail!("--c-bar must be finite");
        }
        sys.c_bar = c;
    }
    Ok(sys)
}

/// Parses "a,b,c" into exactly n numbers.
pub fn parse_vector(s: &str, n: usize, what: &str) -> anyhow::Result<Vec<f64>> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            let p = p.trim();
            p.parse::<f64>()
                .map_err(|_| anyhow!("{what}: `{p}` is not a number"))
        })
        .collect::<anyhow::Result<_>>()?;
    if v.len() != n {
        bail!(
            "{what} needs {n} comma-separated values (one per state), got {}",
            v.len()
        );
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        bail!("{what}: {bad} is not finite");
    }
    Ok(v)
}

fn parse_grid(s: &str) -> anyhow::Result<(usize, usize)> {
    let parts: Vec<&str> = s.split(',').collect();
    let parse = |p: &str| -> anyhow::Result<usize> {
        p.trim()
            .parse::<usize>()
            .map_err(|_| anyhow!("--grid: `{p}` is not a whole number"))
    };
    let (nx, ny) = match parts.as_slice() {
        [a] => (parse(a)?, parse(a)?),
        [a, b] => (parse(a)?, parse(b)?),
        _ => bail!("--grid takes NX,NY"),
    };
    if nx < 2 || ny < 2 || nx * ny > 64_000_000 {
        bail!("--grid {nx},{ny}: each side must be ≥ 2 and NX·NY ≤ 64e6");
    }
    Ok((nx, ny))
}

fn print_json<T: serde::Serialize>(v: &T) {
    let text =
        serde_json::to_string_pretty(v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    outln!("{text}");
}

fn print_check_text(sys: &System, r: &analysis::ConditionsReport) {
    outln!(
        "{} — μ_{} with c̄ = {}, grid {} per axis, {} Σ points",
        sys.scenario.name,
        r.norm,
        r.c_bar,
        r.grid,
        r.sigma_points
    );
    let names = [
        ("μ(∂F⁺/∂x) ≤ −c̄ on S̄⁺", "worst μ"),
        ("μ(∂F⁻/∂x) ≤ −c̄ on S̄⁻", "worst μ"),
        ("μ(g(u⁺−u⁻)∇Hᵀ) = 0 on Σ", "largest |μ|"),
    ];
    for (c, (name, label)) in r.conditions.iter().zip(names) {
        // The shortest decimal that round-trips: 4.4e-8 is not "0.000000".
        let worst = c.worst.map_or("—".to_string(), |w| format!("{w:?}"));
        let at =
            c.at.as_ref()
                .map_or(String::new(), |a| format!(" at {a:?}"));
        let undef = if c.undefined > 0 {
            format!(
                ", {} undefined points (first at {:?})",
                c.undefined, c.undefined_at
            )
        } else {
            String::new()
        };
        outln!(
            "  [{}] condition {}: {name}: {label} {worst}{at} over {} points{undef}",
            if c.holds { "ok" } else { "FAIL" },
            c.id,
            c.points
        );
    }
    if r.singular_sigma_points > 0 {
        outln!(
            "  [FAIL] 0 is not a regular value of H: ∇H vanishes at {} Σ point(s), first at {:?} — the theorem does not apply there",
            r.singular_sigma_points,
            r.singular_at.clone().unwrap_or_default()
        );
    }
    for d in &r.discontinuities {
        outln!("  [FAIL] {d}");
    }
    match r.rate {
        Some(c) => outln!("  rate c = min(c1, c2) = {c:?}"),
        None => outln!("  rate: no points checked"),
    }
    outln!(
        "  {}",
        if r.holds {
            "all conditions hold"
        } else {
            "some condition fails"
        }
    );
}

fn print_jacobians(sys: &System) {
    let states = &sys.scenario.states;
    let show = |title: &str, m: Vec<Vec<String>>| {
        outln!("{title}");
        for (i, row) in m.iter().enumerate() {
            outln!(
                "  d/d({}) of row {}: [{}]",
                states.join(", "),
                i + 1,
                row.join(", ")
            );
        }
    };
    show("∂f/∂x:", sys.jacobian_text(Loop::Open));
    outln!(
        "F⁺ = f + g·u⁺ = [{}]  with u⁺ = [{}]",
        sys.field_text(true).join(", "),
        sys.input_text(true).join(", ")
    );
    show("∂F⁺/∂x:", sys.jacobian_text(Loop::Plus));
    outln!(
        "F⁻ = f + g·u⁻ = [{}]  with u⁻ = [{}]",
        sys.field_text(false).join(", "),
        sys.input_text(false).join(", ")
    );
    show("∂F⁻/∂x:", sys.jacobian_text(Loop::Minus));
}

/// A validated simulate request.
pub struct SimConfig {
    /// Initial states to simulate (one or two; or the scenario's pairs).
    pub runs: Vec<(Vec<f64>, Option<Vec<f64>>, f64)>,
    /// Options (t_end is set per run).
    pub opts: SimOptions,
    /// Whether --x0 was given (CSV allowed).
    pub single: bool,
}

impl SimConfig {
    /// Validates the simulate arguments against the scenario.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sys: &System,
        x0: Option<String>,
        y0: Option<String>,
        t_end: Option<f64>,
        dt: Option<f64>,
        rtol: Option<f64>,
        atol: Option<f64>,
        open_loop: bool,
        mode: ModeArg,
        eps: f64,
    ) -> anyhow::Result<Self> {
        let sc = &sys.scenario;
        let n = sys.n;
        let positive = |v: Option<f64>, what: &str| -> anyhow::Result<()> {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                bail!("{what} must be positive and finite, got {v}");
            }
            Ok(())
        };
        positive(t_end, "--t-end")?;
        positive(dt, "--dt")?;
        positive(rtol, "--rtol")?;
        positive(atol, "--atol")?;
        if !(eps.is_finite() && eps > 0.0) {
            bail!("--eps must be positive, got {eps}");
        }
        let method = if open_loop {
            Method::OpenLoop
        } else {
            match mode {
                ModeArg::Filippov => Method::Filippov,
                ModeArg::Regularized => Method::Regularized { eps },
            }
        };
        let runs = match x0 {
            Some(x) => {
                let x = parse_vector(&x, n, "--x0")?;
                let y = y0.map(|y| parse_vector(&y, n, "--y0")).transpose()?;
                vec![(
                    x,
                    y,
                    t_end.unwrap_or_else(|| sc.pairs.first().map_or(5.0, |p| p.t_end)),
                )]
            }
            None => {
                if y0.is_some() {
                    bail!("--y0 needs --x0");
                }
                if sc.pairs.is_empty() {
                    bail!("the scenario has no [[pairs]]; give --x0 (and --y0)");
                }
                sc.pairs
                    .iter()
                    .map(|p| (p.x0.clone(), Some(p.y0.clone()), t_end.unwrap_or(p.t_end)))
                    .collect()
            }
        };
        let dt_v = dt.unwrap_or(sc.simulation.dt);
        for (_, _, t) in &runs {
            if t / dt_v > 5.0e6 {
                bail!(
                    "t_end / dt = {} samples is too many (at most 5e6)",
                    t / dt_v
                );
            }
        }
        Ok(Self {
            single: runs.len() == 1,
            runs,
            opts: SimOptions {
                dt: dt_v,
                rtol: rtol.unwrap_or(sc.simulation.rtol),
                atol: atol.unwrap_or(sc.simulation.atol),
                method,
                ..SimOptions::default()
            },
        })
    }
}

fn simulate_cmd(sys: &System, cfg: &SimConfig, format: Format) -> Result<u8, CliError> {
    let mut all_ok = true;
    let mut trajectories: Vec<Trajectory> = Vec::new();
    let mut pairs = Vec::new();
    for (x0, y0, t_end) in &cfg.runs {
        let opts = SimOptions {
            t_end: *t_end,
            ..cfg.opts.clone()
        };
        let a = sim::simulate(sys, x0, &opts);
        all_ok &= a.termination.kind == TerminationKind::Completed;
        let b = y0.as_ref().map(|y| sim::simulate(sys, y, &opts));
        if let Some(b) = &b {
            all_ok &= b.termination.kind == TerminationKind::Completed;
        }
        let effort_cont = if sys.has_continuous_law() {
            let o = SimOptions {
                method: Method::Continuous,
                ..opts.clone()
            };
            Some(sim::simulate(sys, x0, &o).effort)
        } else {
            None
        };
        pairs.push((trajectories.len(), b.is_some(), effort_cont));
        trajectories.push(a);
        if let Some(b) = b {
            trajectories.push(b);
        }
    }
    if format == Format::Csv {
        if !cfg.single || cfg.runs[0].1.is_some() {
            return Err(bad_input(anyhow!(
                "--format csv needs --x0 only (one trajectory)"
            )));
        }
        let t = &trajectories[0];
        outln!("t,{}", sys.scenario.states.join(","));
        for (ti, s) in t.t.iter().zip(&t.states) {
            let row: Vec<String> = s.iter().map(|v| format!("{v:.17e}")).collect();
            outln!("{ti},{}", row.join(","));
        }
        if t.termination.kind != TerminationKind::Completed {
            eprintln!(
                "contraction-lab: trajectory ended early: {}",
                t.termination.message
            );
        }
        return Ok(if all_ok { 0 } else { 3 });
    }
    let mut json_traj: Vec<serde_json::Value> = Vec::new();
    let mut json_pairs: Vec<serde_json::Value> = Vec::new();
    for (start, has_pair, effort_cont) in &pairs {
        let mut a = serde_json::to_value(&trajectories[*start]).unwrap_or_default();
        if let Some(e) = effort_cont {
            a["effort_continuous"] = serde_json::json!(e);
        }
        json_traj.push(a);
        if *has_pair {
            json_traj.push(serde_json::to_value(&trajectories[start + 1]).unwrap_or_default());
            let (d, b) = sim::distance_and_bound(
                &trajectories[*start],
                &trajectories[start + 1],
                &sys.norm,
                sys.c_bar,
            );
            json_pairs.push(serde_json::json!({"distance": d, "bound": b}));
        }
    }
    let mut doc = serde_json::json!({ "trajectories": json_traj });
    if let Some(first) = json_pairs.first() {
        doc["distance"] = first["distance"].clone();
        doc["bound"] = first["bound"].clone();
    }
    if json_pairs.len() > 1 {
        doc["pairs"] = serde_json::Value::Array(json_pairs);
    }
    print_json(&doc);
    Ok(if all_ok { 0 } else { 3 })
}

/// Entry point used by `main`: parses, runs, prints errors once, maps exit codes.
pub fn main_with_args(cli: Cli) -> ExitCode {
    let Some(cmd) = cli.command else {
        return ExitCode::SUCCESS;
    };
    match run(cmd) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("contraction-lab: error: {:#}", e.error);
            ExitCode::from(e.code)
        }
    }
}
