//! Benchmarks the issues ask for (run with `cargo bench --bench perf`; release build):
//! - the 1024² μ1 and μ2 maps of f = (−4x1, x2² − 6x2 + sin(x1)x2) against a hand-written
//!   closure doing the same per point, single-threaded (per core) and on all cores;
//! - the Example 1 pair (x0 = (1,4), y0 = (2,5)) to t = 3 at rtol 1e-9, and to t = 10;
//! - a 512² map after an edit (the playground's whole analysis job);
//! - the design assistant: certificates of Example 1 (proved, and refuted for u⁺ = −5·x2)
//!   and Example 2, LP syntheses of the paper's two designs, an SOCP synthesis (μ2).
//!
//! Prints a table; docs/performance.md records the figures, with the date and machine.

use std::hint::black_box;
use std::time::Instant;

use contraction_lab::core::analysis::{Slice, mu_map, mu_row};
use contraction_lab::core::model::measure::NormKind;
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::system::{Loop, System};
use contraction_lab::core::sim::{SimOptions, simulate};
use contraction_lab::jobs::Resumable;

/// The tests' exact solutions (the Example 1 pair's closed form for the error column).
#[allow(dead_code)]
#[path = "../tests/it/reference.rs"]
mod reference;

const N: usize = 1024;

fn bench_system(norm: &str) -> System {
    let text = format!(
        r#"
states = ["x1", "x2"]
f = ["-4*x1", "x2^2 - 6*x2 + sin(x1)*x2"]
[measure]
norm = "{norm}"
c_bar = 2.0
[region]
x1 = [-10.0, 10.0]
x2 = [-10.0, 7.0]
"#
    );
    System::new(&Scenario::from_toml(&text).unwrap()).unwrap()
}

/// Best of `reps` runs, in seconds.
fn best<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        f();
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn hand_written(kind: NormKind, slice: &Slice, out: &mut [f64]) {
    for iy in 0..N {
        let x2 = slice.y[0] + iy as f64 * (slice.y[1] - slice.y[0]) / (N - 1) as f64;
        let row = &mut out[iy * N..(iy + 1) * N];
        for (ix, o) in row.iter_mut().enumerate() {
            let x1 = slice.x[0] + ix as f64 * (slice.x[1] - slice.x[0]) / (N - 1) as f64;
            let (j11, j12, j21, j22) = (-4.0, 0.0, x1.cos() * x2, 2.0 * x2 - 6.0 + x1.sin());
            *o = match kind {
                NormKind::One => f64::max(j11 + f64::abs(j21), j22 + f64::abs(j12)),
                NormKind::Inf => f64::max(j11 + f64::abs(j12), j22 + f64::abs(j21)),
                NormKind::Two => {
                    let m = 0.5 * (j11 + j22);
                    let d = 0.5 * (j11 - j22);
                    let o = 0.5 * (j12 + j21);
                    m + (d * d + o * o).sqrt()
                }
            };
        }
    }
}

fn main() {
    // `cargo bench --bench perf -- vector` (or `startup`) runs that table alone; other
    // arguments (cargo bench passes --bench) are ignored.
    if let Some(only) = std::env::args().skip(1).find(|a| !a.starts_with('-')) {
        match only.as_str() {
            "vector" => return vector_map_benchmarks(),
            other => println!("(unknown table {other:?}: running all)"),
        }
    }
    println!(
        "contraction-lab benchmarks (release build, {} threads for the parallel rows)",
        rayon::current_num_threads()
    );
    println!();
    println!("| task | ours | hand-written closure | ratio |");
    println!("|---|---|---|---|");
    for (name, kind) in [("μ1", NormKind::One), ("μ2", NormKind::Two)] {
        let sys = bench_system(kind.as_str());
        let slice = Slice::from_system(&sys);
        let mut out = vec![0.0; N * N];
        let t_hand = best(5, || hand_written(kind, &slice, black_box(&mut out)));
        let check = out.clone();
        let prog = sys.jacobian_program(Loop::Open);
        let mut scratch = prog.scratch();
        let t_ours = best(5, || {
            for iy in 0..N {
                mu_row(
                    &sys,
                    Loop::Open,
                    &slice,
                    N,
                    N,
                    iy,
                    &mut scratch,
                    black_box(&mut out[iy * N..(iy + 1) * N]),
                );
            }
        });
        let max_diff = out
            .iter()
            .zip(&check)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(max_diff < 1e-12, "maps differ by {max_diff}");
        let per_point = |t: f64| t / (N * N) as f64 * 1e9;
        println!(
            "| 1024² {name} map, 1 core | {:.2} ns/point | {:.2} ns/point | {:.2}× |",
            per_point(t_ours),
            per_point(t_hand),
            t_ours / t_hand
        );
        let t_par = best(5, || {
            black_box(mu_map(&sys, Loop::Open, &slice, N, N));
        });
        println!(
            "| 1024² {name} map, all cores | {:.2} ns/point ({:.1} ms) | | |",
            per_point(t_par),
            t_par * 1e3
        );
    }
    println!();

    // The Example 1 pair as scipy's solve_ivp is timed (scripts/bench_scipy.py): final state
    // only, events on. Error: max relative error at t = 3 against the closed form.
    let (sc, ex_x) = reference::example1_crossing([1.0, 4.0], 3.0);
    let (_, ex_y) = reference::example1_crossing([2.0, 5.0], 3.0);
    let ex1 = System::new(&sc).unwrap();
    let exact = [(ex_x.state)(3.0), (ex_y.state)(3.0)];
    println!(
        "| Example 1 pair, Filippov with events, to t = 3 | time per pair | steps | max rel. error at t = 3 |"
    );
    println!("|---|---|---|---|");
    for (rtol, atol) in [(1e-9, 1e-6), (1e-9, 1e-12), (1e-7, 1e-12), (1e-12, 1e-18)] {
        let opts = SimOptions {
            t_end: 3.0,
            dt: 3.0,
            rtol,
            atol,
            ..SimOptions::default()
        };
        let mut steps = 0;
        let mut err: f64 = 0.0;
        let t = best(200, || {
            let a = simulate(&ex1, &[1.0, 4.0], &opts);
            let b = simulate(&ex1, &[2.0, 5.0], &opts);
            steps = a.stats.steps + b.stats.steps;
            err = 0.0;
            for (traj, want) in [(&a, &exact[0]), (&b, &exact[1])] {
                for (g, w) in traj.states.last().unwrap().iter().zip(want) {
                    err = err.max((g - w).abs() / w.abs());
                }
            }
            black_box((a, b));
        });
        println!(
            "| rtol {rtol:e}, atol {atol:e} | {:.1} µs | {steps} | {err:.2e} |",
            t * 1e6
        );
    }
    let opts = SimOptions {
        t_end: 10.0,
        dt: 0.01,
        rtol: 1e-9,
        atol: 1e-12,
        ..SimOptions::default()
    };
    let t = best(50, || {
        black_box((
            simulate(&ex1, &[1.0, 4.0], &opts),
            simulate(&ex1, &[2.0, 5.0], &opts),
        ));
    });
    println!(
        "| playground click: pair to t = 10, 1001 samples each, rtol 1e-9 | {:.1} µs | | |",
        t * 1e6
    );
    println!();

    let sys = bench_system("1");
    let slice = Slice::from_system(&sys);
    let t = best(5, || {
        let mut job = contraction_lab::jobs::analysis::AnalysisJob::new(
            std::sync::Arc::new(sys.clone()),
            slice.clone(),
            512,
            512,
        );
        while !job.advance(f64::INFINITY) {}
        black_box(job.finish());
    });
    println!(
        "| 512² analysis after an edit (3 μ maps, H, Σ, nullclines, equilibria) | {:.1} ms | | |",
        t * 1e3
    );
    let t = best(5, || {
        black_box(contraction_lab::core::analysis::check_conditions(&sys, 161));
    });
    println!(
        "| conditions over C_d after an edit (161² grid and Σ points) | {:.1} ms | | |",
        t * 1e3
    );
    let t = best(5, || {
        for l in [Loop::Open, Loop::Plus, Loop::Minus] {
            black_box(mu_map(&sys, l, &slice, 512, 512));
        }
    });
    println!(
        "| 512² maps alone (open, plus, minus) | {:.1} ms | | |",
        t * 1e3
    );

    vector_map_benchmarks();
    gpu_benchmarks();
    design_benchmarks();
}

/// The 1024² μ1 and μ2 maps of a system whose Jacobian has sin, cos and tanh (the vector
/// kernels of `expr::vmath`), against numpy + sympy.lambdify (`scripts/bench_numpy_map.py`,
/// run here as a child process so that both sides are measured in one run, side by side).
fn vector_map_benchmarks() {
    let text = r#"
states = ["x1", "x2"]
f = ["-4*x1 + tanh(x2)", "x2^2 - 6*x2 + sin(x1)*x2 + cos(x2)"]
[measure]
norm = "NORM"
c_bar = 2.0
[region]
x1 = [-10.0, 10.0]
x2 = [-10.0, 7.0]
"#;
    let numpy = std::process::Command::new("python3")
        .args(["scripts/bench_numpy_map.py", "--reps", "5"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned());
    let numpy_ns = |key: &str| -> Option<f64> {
        let v: serde_json::Value = serde_json::from_str(numpy.as_deref()?.trim()).ok()?;
        v[key].as_f64()
    };
    println!();
    println!(
        "| sin, cos, tanh system, 1024² | ours, 1 core | ours, all cores | numpy + lambdify, 1 core | numpy / ours (1 core) | numpy / ours (all cores) |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, norm, key) in [
        ("μ1", "1", "mu1_ns_per_point"),
        ("μ2", "2", "mu2_ns_per_point"),
    ] {
        let sys = System::new(&Scenario::from_toml(&text.replace("NORM", norm)).unwrap()).unwrap();
        let slice = Slice::from_system(&sys);
        let mut out = vec![0.0; N * N];
        let prog = sys.jacobian_program(Loop::Open);
        let mut scratch = prog.scratch();
        let t_one = best(7, || {
            for iy in 0..N {
                mu_row(
                    &sys,
                    Loop::Open,
                    &slice,
                    N,
                    N,
                    iy,
                    &mut scratch,
                    black_box(&mut out[iy * N..(iy + 1) * N]),
                );
            }
        });
        let t_par = best(7, || {
            black_box(mu_map(&sys, Loop::Open, &slice, N, N));
        });
        let per_point = |t: f64| t / (N * N) as f64 * 1e9;
        let (one, par) = (per_point(t_one), per_point(t_par));
        match numpy_ns(key) {
            Some(np) => println!(
                "| {name} | {one:.2} ns/point | {par:.2} ns/point | {np:.2} ns/point | {:.1}× | {:.1}× |",
                np / one,
                np / par
            ),
            None => println!(
                "| {name} | {one:.2} ns/point | {par:.2} ns/point | (python3 with numpy and sympy not found) | | |"
            ),
        }
    }
}

/// The μ map on whatever wgpu adapter there is, and on OpenGL ES with WebGL2's limits (the
/// browser's path; lavapipe and llvmpipe, CPU rasterisers, on the CI machine).
fn gpu_benchmarks() {
    use contraction_lab::render::GpuMap;
    match GpuMap::new() {
        Ok(gpu) => gpu_benchmarks_on(gpu),
        Err(_) => println!("\n(no wgpu adapter: no GPU map figures)"),
    }
    match GpuMap::webgl2_like() {
        Ok(gpu) => gpu_benchmarks_on(gpu),
        Err(_) => println!("\n(no OpenGL ES adapter: no figures of the browser's path)"),
    }
}

/// On `gpu`: the first map of a system (the pipeline built), then best of 5 of the same and
/// of a parameter's new value (the same pipeline), 512², maps and image read back.
fn gpu_benchmarks_on(mut gpu: contraction_lab::render::GpuMap) {
    use contraction_lab::core::model::shipped::shipped;
    use contraction_lab::render::MapStyle;
    println!();
    println!(
        "| μ map on the GPU ({}, {}), 512², read back | first (pipeline built) | again | a parameter's new value |",
        gpu.adapter_name, gpu.backend
    );
    println!("|---|---|---|---|");
    let style = MapStyle {
        closed: true,
        scale: 1.0,
    };
    for name in ["van_der_pol", "cstr_consecutive", "cstr_jacketed"] {
        let sc = shipped(name);
        let sys = System::new(&sc).unwrap();
        let slice = Slice::from_system(&sys);
        let built = gpu.pipelines_built();
        let t0 = Instant::now();
        gpu.map(&sys, &slice, 512, 512, style).unwrap();
        let first = t0.elapsed().as_secs_f64();
        let again = best(5, || {
            black_box(gpu.map(&sys, &slice, 512, 512, style).unwrap());
        });
        // A slider's step: the parameters' values (c̄ where there are none), not the text
        // (a parameter at 0 or 1 is folded away by the identities, so moving it off them
        // changes the text once: those stay).
        let mut edited = sc.clone();
        if edited.params.is_empty() {
            edited.measure.c_bar *= 1.1;
        }
        edited
            .params
            .values_mut()
            .map(|p| &mut p.value)
            .filter(|v| **v != 0.0 && **v != 1.0)
            .for_each(|v| *v *= 1.1);
        let edited = System::new(&edited).unwrap();
        let param = best(5, || {
            black_box(gpu.map(&edited, &slice, 512, 512, style).unwrap());
        });
        assert_eq!(
            gpu.pipelines_built(),
            built + 1,
            "a parameter's value keeps the pipeline"
        );
        println!(
            "| {name} (n = {}, {}) | {:.1} ms | {:.1} ms | {:.1} ms |",
            sys.n,
            sys.norm.kind.as_str(),
            first * 1e3,
            again * 1e3,
            param * 1e3
        );
    }
}

fn design_benchmarks() {
    use contraction_lab::core::design::synthesis::{
        Basis, Objective, SynthesisOptions, synthesize,
    };
    use contraction_lab::core::model::shipped::shipped;
    use contraction_lab::core::verify::certify::{CertifyOptions, certify};
    println!();
    println!("| design assistant | time | result |");
    println!("|---|---|---|");
    let ex1 = shipped("example1");
    let mut weak = ex1.clone();
    weak.u_plus = Some(vec!["-5*x2".into()]);
    for (name, sc) in [
        ("certify Example 1 (u+ = -10 x2) on C_d", ex1.clone()),
        ("certify u+ = -5 x2 (first counterexample)", weak),
        ("certify Example 2 on [-50, 50]²", shipped("example2")),
    ] {
        let sys = System::new(&sc).unwrap();
        let mut cert = None;
        let t = best(5, || {
            cert = Some(certify(&sys, &CertifyOptions::default()).unwrap())
        });
        let c = cert.unwrap();
        println!(
            "| {name} | {:.3} ms | {} ({} boxes evaluated) |",
            t * 1e3,
            c.verdict.as_str(),
            c.evaluated
        );
    }
    let cases = [
        (
            "synthesize Example 1, basis {x2}",
            ex1.clone(),
            "x2",
            Objective::MaxAbs,
        ),
        (
            "synthesize Example 1, monomials:2",
            ex1,
            "monomials:2",
            Objective::MaxAbs,
        ),
        (
            "synthesize Example 2, monomials:2, sum |theta|",
            shipped("example2"),
            "monomials:2",
            Objective::SumAbs,
        ),
        (
            "synthesize damped pendulum (mu2, metric P, SOCP), {theta, omega, sin theta}",
            shipped("damped_pendulum"),
            "theta, omega, sin(theta)",
            Objective::MaxAbs,
        ),
    ];
    for (name, sc, basis, objective) in cases {
        let opts = SynthesisOptions {
            basis: basis.parse::<Basis>().unwrap(),
            objective,
            certify: None,
            ..Default::default()
        };
        let mut out = None;
        let t = best(3, || out = Some(synthesize(&sc, &opts)));
        let r = match out.unwrap() {
            Ok(s) => format!(
                "u+ = {} ({} LP points)",
                s.u_plus.join(", "),
                s.constraint_points
            ),
            Err(e) => format!("error: {e}"),
        };
        println!("| {name} | {:.1} ms | {r} |", t * 1e3);
    }
    beyond_the_plane();
}

/// n = 3 and 4 in the 2-norm: LMIs by cutting planes, the μ2 enclosure for n ≥ 3.
fn beyond_the_plane() {
    use contraction_lab::core::design::synthesis::{SynthesisOptions, synthesize};
    use contraction_lab::core::model::shipped::shipped;
    use contraction_lab::core::verify::certify::{CertifyOptions, certify};
    for stem in ["cstr_consecutive", "cstr_jacketed", "three_state_two_norm"] {
        let sc = shipped(stem);
        let sys = System::new(&sc).unwrap();
        let mut cert = None;
        let t = best(2, || {
            cert = Some(certify(&sys, &CertifyOptions::default()).unwrap())
        });
        let c = cert.unwrap();
        println!(
            "| certify {stem} (n = {}, mu2) on C_d | {:.0} ms | {} ({} boxes evaluated) |",
            sys.n,
            t * 1e3,
            c.verdict.as_str(),
            c.evaluated
        );
    }
    for stem in ["cstr_consecutive", "cstr_jacketed"] {
        let sys = std::sync::Arc::new(System::new(&shipped(stem)).unwrap());
        let slice = Slice::from_system(&sys);
        let samples = contraction_lab::core::analysis::Hidden::for_window(
            &sys,
            &slice,
            256 * 256,
            contraction_lab::jobs::projection::PROJECTION_STATES,
        );
        let t_map = best(2, || {
            black_box(contraction_lab::core::analysis::project(
                &sys,
                &slice,
                256,
                256,
                contraction_lab::jobs::projection::PROJECTION_STATES,
            ));
        });
        let mut worst = None;
        let t_job = best(1, || {
            use contraction_lab::jobs::Resumable;
            let mut job = contraction_lab::jobs::projection::ProjectionJob::new(
                std::sync::Arc::clone(&sys),
                slice.clone(),
                256,
                256,
            );
            while !job.advance(f64::INFINITY) {}
            worst = Some(job.finish());
        });
        let w = worst.unwrap();
        println!(
            "| worst over the hidden states, {stem} (n = {}) at 256² ({} samples per point) | {:.0} ms, with the guard {:.0} ms | {} of {} guard cells proved |",
            sys.n,
            samples.len(),
            t_map * 1e3,
            t_job * 1e3,
            w.proved_cells(),
            w.proved.len()
        );
    }
    for stem in ["cstr_consecutive", "cstr_jacketed"] {
        let sc = shipped(stem);
        let mut found = None;
        let t = best(1, || {
            found = Some(contraction_lab::core::design::metric::search_metric(
                &sc, 41,
            ))
        });
        let r = match found.unwrap() {
            Ok(m) => format!(
                "rate {:.4} on {:?} S+/S-/Σ samples, κ = {:.2}, check {}",
                m.rate,
                m.points,
                m.condition,
                if m.check.holds { "holds" } else { "fails" }
            ),
            Err(e) => format!("error: {e}"),
        };
        println!(
            "| metric search {stem} (n = {}, cutting-plane LMIs) | {:.0} ms | {r} |",
            sc.n(),
            t * 1e3
        );
    }
    for stem in ["cstr_consecutive", "cstr_jacketed"] {
        let sc = shipped(stem);
        for certified in [false, true] {
            let mut opts = SynthesisOptions::default();
            if !certified {
                opts.certify = None;
            }
            let mut out = None;
            let t = best(1, || out = Some(synthesize(&sc, &opts)));
            let r = match out.unwrap() {
                Ok(s) => format!(
                    "{} coefficients, {} rounds, {}",
                    s.theta.iter().map(Vec::len).sum::<usize>(),
                    s.rounds,
                    s.certificate
                        .as_ref()
                        .map_or("not certified (none asked)", |c| c.verdict.as_str())
                ),
                Err(e) => format!("error: {e}"),
            };
            println!(
                "| synthesize {stem} (n = {}, mu2, monomials:2){} | {:.0} ms | {r} |",
                sc.n(),
                if certified { " + certificate" } else { "" },
                t * 1e3
            );
        }
    }
}
