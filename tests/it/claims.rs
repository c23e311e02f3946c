//! The claims harness (issue #27, "every claim is true, in every command"): random systems of
//! the language (jumps, undefined powers/logs/roots, kinks, parameters, n = 2–4) and every
//! verdict-bearing output beyond the certificate (which `interval_properties` covers) checked
//! against an independent truth: forward invariance against Filippov simulations from the
//! faces and a dense sampling of the field on them; the rate under a mis-measured H against
//! pairs simulated under a biased switch and a dense sampling of μ in the widened sets; the
//! disturbance tube against disturbed pairs and the gain against a dense sampling; the
//! synthesis against its own certificate, a dense sampling and a law known to exist; the
//! metric command's exit against the certificate with the metric.
//!
//! Each claim runs a fixed number of cases from a fixed seed and prints (with `--nocapture`)
//! how many it tried and what the verdicts were, with their reasons.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::Arc;

use contraction_lab::core::design::synthesis::{
    Basis, Objective, SynthesisError, SynthesisOptions, synthesize, with_u_plus,
};
use contraction_lab::core::model::scenario::{DisturbanceSpec, Scenario};
use contraction_lab::core::model::system::{Field, Loop, System};
use contraction_lab::core::sim::{self, SimOptions};
use contraction_lab::core::verify::certify::{CertifyOptions, Verdict, certify};
use contraction_lab::core::verify::invariance::{Invariance, check_invariance, largest_box};
use contraction_lab::core::verify::robust;
use contraction_lab::ui::simulate_pair;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

// ---------------------------------------------------------------------------------------
// The outcome counts.

/// Per claim: cases tried and the verdicts with their reasons.
#[derive(Default)]
struct Tally {
    tried: usize,
    counts: BTreeMap<String, usize>,
}

impl Tally {
    fn count(&mut self, what: impl Into<String>) {
        *self.counts.entry(what.into()).or_default() += 1;
    }

    fn print(&self, claim: &str, secs: f64) {
        eprintln!("claim {claim}: {} cases in {secs:.1} s", self.tried);
        for (k, v) in &self.counts {
            eprintln!("  {v:4}  {k}");
        }
    }
}

/// Runs `cases` cases of `strategy` from a fixed seed (shrinking a failure), counting.
fn run_claim<S: Strategy>(
    claim: &str,
    cases: u32,
    strategy: S,
    check: impl Fn(S::Value, &mut Tally) -> Result<(), TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let started = std::time::Instant::now();
    let tally = RefCell::new(Tally::default());
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 64,
        ..Config::default()
    };
    let mut runner =
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha));
    let result = runner.run(&strategy, |v| {
        let mut t = tally.borrow_mut();
        t.tried += 1;
        check(v, &mut t)
    });
    tally.borrow().print(claim, started.elapsed().as_secs_f64());
    if let Err(e) = result {
        panic!("claim {claim}: {e}");
    }
}

// ---------------------------------------------------------------------------------------
// Random systems of the language.

/// A piece of the language in two of the states (`A`, `B`) and the parameter `p`: smooth,
/// kinks, jumps, domains; `tame`: the smooth pieces and the kinks only (Lipschitz, defined
/// everywhere).
fn piece_of(tame: bool) -> impl Strategy<Value = String> {
    let smooth = prop_oneof![
        Just("sin(A + (C))*B"),
        Just("A*B"),
        Just("p*B^2"),
        Just("abs(A - B)"),
        Just("max(A, B)"),
        Just("sat(A + B + (C))"),
        Just("tanh(p*B)"),
        Just("p*A"),
        Just("(p + A)^3"),
    ];
    let any = prop_oneof![
        Just("sin(A + (C))*B"),
        Just("A*B"),
        Just("p*B^2"),
        Just("abs(A - B)"),
        Just("max(A, B)"),
        Just("sat(A + B + (C))"),
        Just("tanh(p*B)"),
        Just("sign(A - (C))"),
        Just("sign(B - (C))*A"),
        Just("sqrt(A + (C))"),
        Just("(B + (C))^2.5"),
        Just("ln(A + (C))"),
        Just("1/(B + (C))"),
        Just("p*A"),
        Just("(p + A)^3"),
    ];
    let template = if tame { smooth.boxed() } else { any.boxed() };
    (template, 0usize..4, 0usize..4, -1.5f64..1.5).prop_map(|(t, a, b, c)| {
        t.replace('A', &format!("x{}", a + 1))
            .replace('B', &format!("x{}", b + 1))
            .replace('C', &format!("{c:.3}"))
    })
}

/// The switching functions: automatic, or typed (a plane, a cube, a sum, kinked).
fn switching() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => Just("auto".to_string()),
        2 => (-1.0f64..1.0).prop_map(|c| format!("xN - ({c:.3})")),
        1 => (-1.0f64..1.0).prop_map(|c| format!("(xN - ({c:.3}))^3")),
        1 => (-1.0f64..1.0).prop_map(|c| format!("x1 + xN - ({c:.3})")),
        // Kinked H: regular where |xN| = c > 0; max(x1, xN) has a corner on Σ.
        1 => (0.1f64..1.0).prop_map(|c| format!("abs(xN) - ({c:.3})")),
        1 => (-1.0f64..1.0).prop_map(|c| format!("max(x1, xN) - ({c:.3})")),
    ]
}

/// A random scenario: n = 2–4 states, f = −a·x + ε·pieces, g a column on the last state
/// (or on all), u⁺ = −k·x_n + ε·piece, u⁻ = 0 or +k'·x_n, a parameter p, any norm, a
/// random box. Pieces name x1..x4: the ones beyond n make the scenario invalid (skipped).
fn random_scenario(typed_h: bool) -> impl Strategy<Value = String> {
    prop_oneof![scenario_of(typed_h, false), scenario_of(typed_h, true)]
}

/// `tame`: pieces defined and Lipschitz everywhere, smaller, g on the last state only, u⁻ = 0
/// and Σ = {x_n = c ≥ 0} where u⁺ = −k x_n jumps the right way (often certified).
fn scenario_of(typed_h: bool, tame: bool) -> impl Strategy<Value = String> {
    let scale = if tame { 0.3 } else { 0.6 };
    let f = (
        2usize..=4,
        1.0f64..4.0,
        prop_oneof![Just(0.0), 0.0f64..scale],
        proptest::collection::vec(piece_of(tame), 4),
    );
    let u_minus = if tame {
        Just(None).boxed()
    } else {
        prop_oneof![Just(None), (0.0f64..3.0).prop_map(Some)].boxed()
    };
    let h = if tame {
        (0.0f64..1.0).prop_map(|c| format!("xN - ({c:.3})")).boxed()
    } else {
        switching().boxed()
    };
    let u = (0.0f64..6.0, 0.0f64..scale, piece_of(tame), u_minus);
    let rest = (
        (
            prop_oneof![Just("1"), Just("2"), Just("inf")],
            prop_oneof![
                2 => Just(None),
                1 => proptest::collection::vec(0.3f64..3.0, 4).prop_map(Some),
            ],
        ),
        0.2f64..1.5,
        h,
        any::<bool>().prop_map(move |b| b && !tame),
        -1.0f64..1.0,
        proptest::collection::vec((-2.0f64..0.0, 0.5f64..3.0, any::<bool>()), 4),
    );
    (f, u, rest).prop_map(
        move |((n, a, e, pieces), (k, e2, p3, um), ((norm, weights), c_bar, h, all_g, p, bx))| {
            // Diagonal weights W (the first 1) for a weighted norm, a third of the cases.
            let weights = weights.map_or(String::new(), |w| {
                let w: Vec<String> = (0..n).map(|i| if i == 0 { "1.0".into() } else { format!("{:.3}", w[i]) }).collect();
                format!("weights = [{}]\n", w.join(", "))
            });
            let names: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
            // Pieces that name a state beyond n are folded onto x1.
            let fold = |s: &str| {
                let mut s = s.to_string();
                for i in n + 1..=4 {
                    s = s.replace(&format!("x{i}"), "x1");
                }
                s
            };
            let f: Vec<String> = (0..n)
                .map(|i| format!("\"-({a:.3})*x{} + ({e:.3})*({})\"", i + 1, fold(&pieces[i])))
                .collect();
            let g: Vec<String> = (0..n)
                .map(|i| {
                    if all_g || i + 1 == n {
                        "[\"1\"]".to_string()
                    } else {
                        "[\"0\"]".to_string()
                    }
                })
                .collect();
            let xn = format!("x{n}");
            let mut h = h.replace("xN", &xn);
            if typed_h && h == "auto" {
                h = format!("{xn} - 0.1");
            }
            let u_minus = um.map_or(String::new(), |k2| format!("u_minus = [\"({k2:.3})*{xn}\"]\n"));
            let region: Vec<String> = names
                .iter()
                .zip(&bx)
                .map(|(s, (lo, w, around))| {
                    // Half the boxes around 0 (where −a·x points inward), half anywhere.
                    let hi = if *around { w.max(-lo + 0.2) } else { lo + w };
                    format!("{s} = [{lo:.3}, {hi:.3}]")
                })
                .collect();
            format!(
                "states = [{}]\nf = [{}]\ng = [{}]\nu_plus = [\"-({k:.3})*{xn} + ({e2:.3})*({})\"]\n{u_minus}switching = \"{h}\"\n[params]\np = {p:.3}\n[measure]\nnorm = \"{norm}\"\n{weights}c_bar = {c_bar:.3}\n[region]\n{}\n",
                names.iter().map(|s| format!("\"{s}\"")).collect::<Vec<_>>().join(", "),
                f.join(", "),
                g.join(", "),
                fold(&p3),
                region.join("\n"),
            )
        },
    )
}

/// A reason without its box count (so that equal reasons are counted together).
fn without_counts(s: &str) -> String {
    s.split("; ")
        .map(|part| match part.find(" (") {
            Some(k) if part[k..].contains("face box") => &part[..k],
            _ => part,
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn compile(text: &str) -> Option<(Scenario, System)> {
    let sc = Scenario::from_toml(text).ok()?;
    let sys = System::new(&sc).ok()?;
    Some((sc, sys))
}

/// `per_axis` points per axis over a box, its faces included.
fn grid(region: &[[f64; 2]], per_axis: usize) -> Vec<Vec<f64>> {
    let n = region.len();
    let total = per_axis.pow(n as u32);
    (0..total)
        .map(|mut k| {
            region
                .iter()
                .map(|[lo, hi]| {
                    let i = k % per_axis;
                    k /= per_axis;
                    if i + 1 == per_axis {
                        *hi
                    } else {
                        lo + (hi - lo) * i as f64 / (per_axis - 1) as f64
                    }
                })
                .collect()
        })
        .collect()
}

fn per_axis(n: usize, points: usize) -> usize {
    ((points as f64).powf(1.0 / n as f64).floor() as usize).max(3)
}

fn inside(region: &[[f64; 2]], x: &[f64], tol: f64) -> bool {
    x.iter()
        .zip(region)
        .all(|(v, [lo, hi])| *v >= lo - tol * (hi - lo) && *v <= hi + tol * (hi - lo))
}

/// A deterministic point of the box from a seed in [0, 1)^n (a face when `face` is some).
fn point_in(region: &[[f64; 2]], t: &[f64], face: Option<(usize, bool)>) -> Vec<f64> {
    region
        .iter()
        .enumerate()
        .map(|(i, [lo, hi])| match face {
            Some((f, upper)) if f == i => {
                if upper {
                    *hi
                } else {
                    *lo
                }
            }
            _ => lo + (hi - lo) * t[i % t.len()],
        })
        .collect()
}

fn field(sys: &System, which: Field, x: &[f64]) -> Vec<f64> {
    let mut ev = sys.evaluator();
    let mut dx = vec![0.0; sys.n];
    let mut u = vec![0.0; sys.m];
    ev.field(which, x, &mut dx, &mut u);
    dx
}

fn mu_at(sys: &System, l: Loop, x: &[f64]) -> f64 {
    let mut ev = sys.evaluator();
    let mut j = vec![0.0; sys.n * sys.n];
    ev.jacobian(l, x, &mut j);
    sys.norm.mu(&j, sys.n)
}

// ---------------------------------------------------------------------------------------
// 1. Forward invariance.

/// Checks an invariance verdict against the truth; returns the verdict's label.
fn check_invariance_claim(text: &str, starts: &[f64]) -> Result<String, TestCaseError> {
    let Some((sc, sys)) = compile(text) else {
        return Ok("skipped: does not compile".into());
    };
    let region = sc.region_box();
    let inv = match check_invariance(&sys, &region, 10, 3.0) {
        Ok(inv) => inv,
        Err(e) => return Ok(format!("refused: {e}")),
    };
    judge_invariance(text, &sc, &sys, &inv, starts)
}

/// Judges an invariance verdict for the box of `sc` against simulations and sampling.
fn judge_invariance(
    text: &str,
    sc: &Scenario,
    sys: &System,
    inv: &Invariance,
    starts: &[f64],
) -> Result<String, TestCaseError> {
    let (sc, sys) = (sc.clone(), sys);
    let region = sc.region_box();
    let n = sys.n;
    let mut ev = sys.evaluator();
    match inv.verdict {
        Verdict::Certified => {
            // The field on every face points inward (non-strictly) wherever it acts.
            let pts = grid(&region, per_axis(n, 4000));
            for x in &pts {
                let h = ev.h_value(x);
                prop_assert!(
                    h.is_finite(),
                    "H undefined at {x:?} on a certified face\n{text}"
                );
                for i in 0..n {
                    for (value, sign) in [(region[i][0], 1.0), (region[i][1], -1.0)] {
                        if x[i] != value {
                            continue;
                        }
                        for (acts, fld) in [(h >= 0.0, Field::Plus), (h <= 0.0, Field::Minus)] {
                            if !acts {
                                continue;
                            }
                            let f = field(sys, fld, x);
                            prop_assert!(
                                f[i].is_finite() && sign * f[i] >= -1e-9 * (1.0 + f[i].abs()),
                                "{fld:?} points out at {x:?}: F_{i} = {}\n{text}",
                                f[i]
                            );
                        }
                    }
                }
            }
            // Filippov solutions from the faces and the inside stay in C_d.
            let opts = SimOptions {
                t_end: 2.0,
                dt: 0.02,
                max_steps: 20_000,
                max_events: 400,
                ..SimOptions::default()
            };
            for s in 0..2 * n + 2 {
                let face = (s < 2 * n).then_some((s / 2, s % 2 == 1));
                let t: Vec<f64> = (0..n).map(|k| starts[(s + k) % starts.len()]).collect();
                let x0 = point_in(&region, &t, face);
                let tr = sim::simulate(sys, &x0, &opts);
                for (t, x) in tr.t.iter().zip(&tr.states) {
                    prop_assert!(
                        inside(&region, x, 1e-6),
                        "from {x0:?}: left C_d at t = {t}, x = {x:?} ({:?})\n{text}",
                        tr.termination
                    );
                }
            }
            Ok("certified".into())
        }
        Verdict::Counterexample => {
            let o = inv.outward.clone().expect("a counterexample has its point");
            let i = sc.states.iter().position(|s| *s == o.state).unwrap();
            let (value, sign) = if o.side == "lower" {
                (region[i][0], 1.0)
            } else {
                (region[i][1], -1.0)
            };
            prop_assert_eq!(o.x[i], value, "the point is on its face\n{}", text);
            prop_assert!(inside(&region, &o.x, 0.0), "{o:?}\n{text}");
            let h = ev.h_value(&o.x);
            prop_assert!(h != 0.0 && h.is_finite(), "{o:?}: H = {h}\n{text}");
            let fld = if h > 0.0 { Field::Plus } else { Field::Minus };
            let f = field(sys, fld, &o.x);
            prop_assert!(
                sign * f[i] < 0.0,
                "{o:?}: F_{i} = {} points inward\n{text}",
                f[i]
            );
            prop_assert!(
                o.f_i[0] <= f[i] && f[i] <= o.f_i[1],
                "{o:?}: F_{i} = {}\n{text}",
                f[i]
            );
            // A short simulation from it leaves C_d across that face (for a while: the
            // field may turn back soon, so ever shorter horizons are tried).
            let left = [1e-2, 1e-3, 1e-4, 1e-5, 1e-6].iter().any(|&tau| {
                let tr = sim::simulate(
                    sys,
                    &o.x,
                    &SimOptions {
                        t_end: tau,
                        dt: tau / 20.0,
                        max_steps: 20_000,
                        ..SimOptions::default()
                    },
                );
                tr.states.iter().any(|x| sign * (x[i] - value) < 0.0)
            });
            prop_assert!(left, "{o:?}: the trajectory did not leave\n{text}");
            Ok("counterexample".into())
        }
        Verdict::Undecided => {
            // An undecided verdict says why.
            prop_assert!(
                inv.notes.len() > 1,
                "undecided without a reason: {inv:?}\n{text}"
            );
            if std::env::var_os("SHOW_CASES").is_some() {
                eprintln!("undecided {:?}\n{text}", inv.notes);
            }
            Ok(format!(
                "undecided: {}",
                without_counts(&inv.notes[1..].join("; "))
            ))
        }
    }
}

#[test]
fn claim_forward_invariance() {
    let strategy = (
        random_scenario(false),
        proptest::collection::vec(0.0f64..1.0, 6),
    );
    run_claim("forward invariance", 200, strategy, |(text, starts), t| {
        let label = check_invariance_claim(&text, &starts)?;
        t.count(label);
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------
// 2. The measurement margin.

fn check_margin_claim(text: &str, eta_frac: f64, seeds: &[f64]) -> Result<String, TestCaseError> {
    let Some((sc, sys)) = compile(text) else {
        return Ok("skipped: does not compile".into());
    };
    let region = sc.region_box();
    let n = sys.n;
    let mut ev = sys.evaluator();
    let pts = grid(&region, per_axis(n, 3000));
    let h_scale = pts
        .iter()
        .map(|x| ev.h_value(x).abs())
        .filter(|v| v.is_finite())
        .fold(1e-12, f64::max);
    let eta = eta_frac * h_scale;
    let c = match robust::rate_under_error(&sys, eta, 1500) {
        Ok(c) => c,
        Err(e) => return Ok(format!("refused: {e}")),
    };
    if c.is_nan() || c <= 0.0 {
        return Ok("no rate proved".into());
    }
    // Sampled μ in the widened sets.
    for x in &pts {
        let h = ev.h_value(x);
        prop_assert!(h.is_finite(), "H undefined at {x:?}\n{text}");
        for (acts, l) in [(h >= -eta, Loop::Plus), (h <= eta, Loop::Minus)] {
            if acts {
                let mu = mu_at(&sys, l, x);
                prop_assert!(
                    mu <= -c + 1e-9 * (1.0 + c.abs()),
                    "η = {eta}: μ({l:?}) = {mu} > −c(η) = {} at {x:?}\n{text}",
                    -c
                );
            }
        }
    }
    // Pairs under a switch biased by a constant e, |e| ≤ η.
    if sc.switching.trim() == "auto" {
        return Ok("rate proved (sampled μ only: automatic H)".into());
    }
    let opts = SimOptions {
        t_end: 1.5,
        dt: 0.01,
        rtol: 1e-10,
        atol: 1e-12,
        max_steps: 30_000,
        max_events: 400,
        ..SimOptions::default()
    };
    for (q, e) in [-eta, eta, eta * (2.0 * seeds[0] - 1.0)]
        .into_iter()
        .enumerate()
    {
        let mut biased = sc.clone();
        biased.switching = format!("({}) + ({e:?})", sc.switching);
        let bsys = System::new(&biased).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let a: Vec<f64> = (0..n).map(|k| seeds[(q + k + 1) % seeds.len()]).collect();
        let b: Vec<f64> = (0..n)
            .map(|k| seeds[(q + 2 * k + 2) % seeds.len()])
            .collect();
        let (x0, y0) = (point_in(&region, &a, None), point_in(&region, &b, None));
        let (x, y) = (
            sim::simulate(&bsys, &x0, &opts),
            sim::simulate(&bsys, &y0, &opts),
        );
        let d0 = sys
            .norm
            .norm_vec(&x0.iter().zip(&y0).map(|(p, q)| p - q).collect::<Vec<_>>());
        for k in 0..x.states.len().min(y.states.len()) {
            if !(inside(&region, &x.states[k], 0.0) && inside(&region, &y.states[k], 0.0)) {
                break;
            }
            let diff: Vec<f64> = x.states[k]
                .iter()
                .zip(&y.states[k])
                .map(|(p, q)| p - q)
                .collect();
            let d = sys.norm.norm_vec(&diff);
            let t = x.t[k];
            let bound = d0 * (-c * t).exp();
            prop_assert!(
                d <= bound * (1.0 + 1e-6) + 1e-8 * (1.0 + d0),
                "e = {e}: |x − y| = {d} > {bound} = e^(−{c} t)|x0 − y0| at t = {t} from {x0:?}, {y0:?}\n{text}"
            );
        }
    }
    Ok("rate proved (sampled μ and biased pairs)".into())
}

#[test]
fn claim_measurement_margin() {
    let strategy = (
        prop_oneof![3 => random_scenario(true), 1 => random_scenario(false)],
        prop_oneof![Just(0.0), Just(1e-3), Just(1e-2), Just(1.0), 0.0f64..0.1],
        proptest::collection::vec(0.0f64..1.0, 7),
    );
    run_claim(
        "measurement margin",
        150,
        strategy,
        |(text, eta, seeds), t| {
            let label = check_margin_claim(&text, eta, &seeds)?;
            t.count(label);
            Ok(())
        },
    );
}

/// `measurement_margin`'s table and η_max are `rate_under_error`'s, and η_max keeps the rate.
#[test]
fn claim_measurement_margin_table_is_the_rate_it_tabulates() {
    let sc = Scenario::from_toml(
        r#"
states = ["x1", "x2"]
f = ["-2*x1 + 0.3*sin(x2)", "-3*x2 + 0.2*x1*x2"]
g = [["0"], ["1"]]
u_plus = ["-x2"]
switching = "x2 - 0.2"
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    )
    .unwrap();
    let sys = System::new(&sc).unwrap();
    let m = robust::measurement_margin(&sys, 1.0, 1500).unwrap();
    for (eta, rate) in &m.table {
        let r = robust::rate_under_error(&sys, *eta, 1500).unwrap();
        assert_eq!(*rate, r, "η = {eta}");
    }
    assert!(m.eta_max > 0.0, "{m:?}");
    assert!(
        robust::rate_under_error(&sys, m.eta_max, 1500).unwrap() >= m.required_rate,
        "{m:?}"
    );
}

// ---------------------------------------------------------------------------------------
// 3. The disturbance tube.

fn check_tube_claim(
    text: &str,
    wbar: f64,
    signal: &str,
    seed: u64,
    starts: &[f64],
) -> Result<String, TestCaseError> {
    let Some((mut sc, sys)) = compile(text) else {
        return Ok("skipped: does not compile".into());
    };
    let region = sc.region_box();
    let n = sys.n;
    // G ≥ the sampled sup of |g_u| in the norm.
    let gain = robust::gain_bound(&sys, 0);
    let pts = grid(&region, per_axis(n, 3000));
    let sym_g: Vec<String> =
        sc.g.as_ref()
            .unwrap()
            .iter()
            .map(|r| r[0].clone())
            .collect();
    let gsys = {
        // g's column as the drift of a scenario: its field at u = 0 is g_u(x).
        let mut s = sc.clone();
        s.f = sym_g;
        s.g = None;
        s.u_plus = None;
        s.u_minus = None;
        s.switching = "1".into();
        System::new(&s).map_err(|e| TestCaseError::fail(e.to_string()))?
    };
    for x in &pts {
        let g = field(&gsys, Field::Plus, x);
        let v = sys.norm.norm_vec(&g);
        prop_assert!(v <= gain, "|g(x)| = {v} > G = {gain} at {x:?}\n{text}");
    }
    let opts = CertifyOptions {
        max_depth: 30,
        max_boxes: 12_000,
        time_limit_secs: 60.0,
        ..Default::default()
    };
    let cert = match certify(&sys, &opts) {
        Ok(c) => c,
        Err(e) => return Ok(format!("refused: {e}")),
    };
    if cert.verdict != Verdict::Certified {
        return Ok(format!("not certified ({})", cert.verdict.as_str()));
    }
    sc.disturbance = Some(DisturbanceSpec {
        input: "u".into(),
        bound: wbar,
        signal: signal.into(),
        seed,
    });
    let sys = Arc::new(System::new(&sc).map_err(|e| TestCaseError::fail(e.to_string()))?);
    let a: Vec<f64> = (0..n).map(|k| starts[k % starts.len()]).collect();
    let b: Vec<f64> = (0..n).map(|k| starts[(k + 3) % starts.len()]).collect();
    let (x0, y0) = (point_in(&region, &a, None), point_in(&region, &b, None));
    let p = simulate_pair(&sys, [&x0, &y0], 2.0, false);
    let d = p
        .disturbed
        .ok_or_else(|| TestCaseError::fail("no disturbed pair"))?;
    prop_assert_eq!(d.rate, cert.rate, "the tube uses the proved rate");
    prop_assert_eq!(d.gain, gain);
    prop_assert_eq!(d.outside_at, None, "left the tube\n{}", text);
    // Recomputed here: the distance against the tube formula, while both are in C_d.
    let d0 = sys
        .norm
        .norm_vec(&x0.iter().zip(&y0).map(|(p, q)| p - q).collect::<Vec<_>>());
    let radius = wbar * gain / cert.rate;
    let mut checked = 0;
    for k in 0..d.x.states.len().min(p.y.states.len()) {
        if !(inside(&region, &d.x.states[k], 0.0) && inside(&region, &p.y.states[k], 0.0)) {
            break;
        }
        let diff: Vec<f64> = d.x.states[k]
            .iter()
            .zip(&p.y.states[k])
            .map(|(p, q)| p - q)
            .collect();
        let dist = sys.norm.norm_vec(&diff);
        let t = d.x.t[k];
        let e = (-cert.rate * t).exp();
        let tube = e * d0 + radius * (1.0 - e);
        prop_assert!(
            dist <= tube * (1.0 + 1e-6) + 1e-9,
            "t = {t}: {dist} outside the tube {tube}\n{text}"
        );
        checked += 1;
    }
    Ok(format!(
        "certified, tube held ({})",
        if checked > 1 {
            "checked"
        } else {
            "left C_d at once"
        }
    ))
}

#[test]
fn claim_disturbance_tube() {
    let strategy = (
        random_scenario(false),
        0.01f64..1.0,
        prop_oneof![Just("random"), Just("plus"), Just("minus")],
        0u64..1000,
        proptest::collection::vec(0.0f64..1.0, 6),
    );
    run_claim(
        "disturbance tube",
        100,
        strategy,
        |(text, w, s, seed, starts), t| {
            let label = check_tube_claim(&text, w, s, seed, &starts)?;
            t.count(label);
            Ok(())
        },
    );
}

// ---------------------------------------------------------------------------------------
// 4. Synthesis.

fn synthesis_options() -> SynthesisOptions {
    SynthesisOptions {
        basis: Basis::Monomials(1),
        objective: Objective::MaxAbs,
        grid: 11,
        verify_grid: 41,
        max_rounds: 6,
        certify: Some(CertifyOptions {
            max_depth: 30,
            max_boxes: 10_000,
            time_limit_secs: 60.0,
            ..Default::default()
        }),
        ..Default::default()
    }
}

/// A system a known linear law u⁺ = −c·x1 − K·x2 makes satisfy conditions 1 and 3 (any
/// norm): f = (−a x1 + b x2 + ε sin x1, c x1 + d x2 + q x2² + w max(x2 − s, 0)²), g = (0, 1), H = x2 − s with
/// s > 0, u⁻ = 0, a ≥ |b| + |c| + |ε| + c̄ + 0.5 (the row and column of x1 the law cannot touch),
/// K so large that the x2 column and row are, and u⁺ ≤ 0 on Σ.
fn feasible_design() -> impl Strategy<Value = String> {
    (
        -2.0f64..2.0,
        -2.0f64..2.0,
        -2.0f64..2.0,
        -0.5f64..0.5,
        -0.3f64..0.3,
        0.2f64..1.0,
        prop_oneof![Just("1"), Just("2"), Just("inf")],
        0.2f64..1.5,
        1.0f64..2.5,
        1.0f64..2.5,
        (prop_oneof![2 => Just(true), 1 => Just(false)], 0.0f64..3.0),
    )
        .prop_map(|(b, c, d, q, eps, s, norm, c_bar, r1, r2, (contracting, w))| {
            let a = b.abs() + c.abs() + eps.abs() + c_bar + 0.5;
            // Half the cases contract in S⁻ by themselves (condition 2, which the law cannot
            // change, then holds): d below every row and column sum of x2.
            let d = if contracting {
                -(c_bar + 2.0 * q.abs() * r2 + b.abs() + c.abs() + 0.3 + d.abs())
            } else {
                d
            };
            format!(
                "states = [\"x1\", \"x2\"]\nf = [\"-({a:.3})*x1 + ({b:.3})*x2 + ({eps:.3})*sin(x1)\", \"({c:.3})*x1 + ({d:.3})*x2 + ({q:.3})*x2^2 + ({w:.3})*max(x2 - ({s:.3}), 0)^2\"]\ng = [[\"0\"], [\"1\"]]\nswitching = \"x2 - ({s:.3})\"\n[measure]\nnorm = \"{norm}\"\nc_bar = {c_bar:.3}\n[region]\nx1 = [{:.3}, {r1:.3}]\nx2 = [{:.3}, {r2:.3}]\n",
                -r1, -r2
            )
        })
}

/// Checks a synthesis against its certificate, a dense sampling and its peak effort.
fn check_synthesis_claim(text: &str) -> Result<String, TestCaseError> {
    let sc = Scenario::from_toml(text).unwrap();
    let opts = synthesis_options();
    let s = match synthesize(&sc, &opts) {
        Ok(s) => s,
        Err(e @ SynthesisError::Infeasible { .. }) => {
            return Err(TestCaseError::fail(format!(
                "a law is known to exist, yet: {e}\n{text}"
            )));
        }
        Err(e) => return Ok(format!("error: {e}")),
    };
    let law = with_u_plus(&sc, &s.u_plus);
    let sys = System::new(&law).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let region = sc.region_box();
    let mut ev = sys.evaluator();
    let pts = grid(&region, 101);
    // The peak: proved above (effort), attained below.
    let peak = s
        .peak
        .clone()
        .ok_or_else(|| TestCaseError::fail("max-abs without a peak"))?;
    prop_assert_eq!(s.effort, peak.upper);
    let mut u = vec![0.0; sys.m];
    let mut sampled = 0.0f64;
    for x in &pts {
        if ev.h_value(x) >= 0.0 {
            ev.input(Field::Plus, x, &mut u);
            sampled = u.iter().fold(sampled, |m, v| m.max(v.abs()));
        }
    }
    prop_assert!(
        s.effort >= sampled,
        "effort {} below the sampled peak {sampled}\n{text}",
        s.effort
    );
    prop_assert!(peak.lower <= peak.upper, "{peak:?}");
    if let Some(at) = &peak.at {
        prop_assert!(
            inside(&region, at, 0.0) && ev.h_value(at) >= 0.0,
            "{peak:?}\n{text}"
        );
        ev.input(Field::Plus, at, &mut u);
        let v = u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        prop_assert!(
            v >= peak.lower,
            "|u⁺| = {v} at {at:?} below the lower {}\n{text}",
            peak.lower
        );
    } else {
        prop_assert_eq!(peak.lower, 0.0);
    }
    let certified = s
        .certificate
        .as_ref()
        .is_some_and(|c| c.verdict == Verdict::Certified);
    let not_holding = if s.holds {
        None
    } else {
        let why = s.certificate.as_ref().map_or("no certificate".into(), |c| {
            let at = c
                .counterexample
                .as_ref()
                .map_or(String::new(), |x| format!(" on condition {}", x.condition));
            format!("{}{at}", c.verdict.as_str())
        });
        let failing: Vec<String> = s
            .check
            .conditions
            .iter()
            .filter(|c| !c.holds)
            .map(|c| c.id.to_string())
            .collect();
        if std::env::var_os("SHOW_CASES").is_some() {
            eprintln!("{why} {:?}\n{text}", s.check.conditions);
        }
        Some(format!(
            "does not hold (certificate {why}; grid fails condition(s) [{}])",
            failing.join(", ")
        ))
    };
    if let Some(label) = &not_holding
        && !certified
    {
        return Ok(label.clone());
    }
    // holds ⇒ certified, by the synthesis and by a certificate run here.
    let cert = s
        .certificate
        .as_ref()
        .ok_or_else(|| TestCaseError::fail("holds without a certificate"))?;
    prop_assert_eq!(cert.verdict, Verdict::Certified);
    let again = certify(&sys, opts.certify.as_ref().unwrap()).unwrap();
    prop_assert_eq!(
        again.verdict,
        Verdict::Certified,
        "the law {:?} re-certified\n{}",
        s.u_plus,
        text
    );
    // A dense sampling of the three conditions.
    let lim = -again.rate + 1e-9;
    for x in &pts {
        let h = ev.h_value(x);
        if h >= 0.0 {
            let mu = mu_at(&sys, Loop::Plus, x);
            prop_assert!(mu <= lim, "condition 1: μ = {mu} at {x:?}\n{text}");
        }
        if h <= 0.0 {
            let mu = mu_at(&sys, Loop::Minus, x);
            prop_assert!(mu <= lim, "condition 2: μ = {mu} at {x:?}\n{text}");
        }
    }
    // Σ = {x2 = s}: g (u⁺ − u⁻) ∇Hᵀ has μ = 0.
    let s_level: f64 = sc
        .switching
        .trim_start_matches("x2 - (")
        .trim_end_matches(')')
        .parse()
        .unwrap();
    for k in 0..=200 {
        let x = [
            region[0][0] + (region[0][1] - region[0][0]) * k as f64 / 200.0,
            s_level,
        ];
        let (fp, fm) = (field(&sys, Field::Plus, &x), field(&sys, Field::Minus, &x));
        let mut grad = [0.0; 2];
        ev.grad_h(&x, &mut grad);
        let m: Vec<f64> = (0..4)
            .map(|q| (fp[q / 2] - fm[q / 2]) * grad[q % 2])
            .collect();
        let mu3 = sys.norm.mu(&m, 2);
        prop_assert!(
            mu3 <= 1e-9 * (1.0 + m.iter().fold(0.0f64, |a, v| a.max(v.abs()))),
            "condition 3: μ = {mu3} at {x:?}\n{text}"
        );
    }
    Ok(
        not_holding.map_or("holds: certified, dense sampling agrees".into(), |l| {
            format!("{l}: the certificate's rate survives dense sampling")
        }),
    )
}

#[test]
fn claim_synthesis_where_a_law_exists() {
    run_claim(
        "synthesis (a linear law exists)",
        40,
        feasible_design(),
        |text, t| {
            let label = check_synthesis_claim(&text)?;
            t.count(label);
            Ok(())
        },
    );
}

/// Where condition 1 cannot hold (∂f1/∂x1 = a > 0 and g = (0, 1): every μ ≥ a), the error
/// is `Infeasible` and names its limits: the coefficients' bound and the margin.
#[test]
fn claim_synthesis_infeasible_names_its_limits() {
    let strategy = (
        0.1f64..2.0,
        -2.0f64..2.0,
        prop_oneof![Just("1"), Just("2"), Just("inf")],
        prop_oneof![Just(0.0), Just(0.5)],
    );
    run_claim(
        "synthesis (no law exists)",
        8,
        strategy,
        |(a, c, norm, margin), t| {
            let text = format!(
                "states = [\"x1\", \"x2\"]\nf = [\"({a:.3})*x1\", \"({c:.3})*x1 - x2\"]\ng = [[\"0\"], [\"1\"]]\nswitching = \"x2\"\n[measure]\nnorm = \"{norm}\"\nc_bar = 0.5\n[region]\nx1 = [-1.0, 1.0]\nx2 = [-1.0, 1.0]\n"
            );
            let sc = Scenario::from_toml(&text).unwrap();
            let opts = SynthesisOptions {
                margin,
                ..synthesis_options()
            };
            match synthesize(&sc, &opts) {
                Err(e @ SynthesisError::Infeasible { .. }) => {
                    let msg = e.to_string();
                    prop_assert!(msg.contains("|θ_k| ≤"), "{msg}");
                    let said = if margin > 0.0 {
                        "a design margin"
                    } else {
                        "no margin"
                    };
                    prop_assert!(msg.contains(said), "{msg}");
                    t.count("infeasible, limits named");
                }
                Ok(s) => {
                    prop_assert!(
                        !s.holds,
                        "a law was said to hold for an unstable x1: {:?}\n{text}",
                        s.u_plus
                    );
                    t.count("a law that does not hold");
                }
                Err(e) => {
                    t.count(format!("other error: {e}"));
                }
            }
            Ok(())
        },
    );
}

// ---------------------------------------------------------------------------------------
// 5. The metric command.

/// `contraction-lab metric FILE --format json` exits 0 only when the certificate with the
/// metric found is certified; the check is said to be sampled in both formats.
#[test]
fn claim_metric_exit_is_the_certificates() {
    let strategy = (
        -1.5f64..1.5,
        0.5f64..3.0,
        0.2f64..1.5,
        prop_oneof![Just(0.0), Just(0.3), Just(0.8)],
    );
    run_claim("metric command", 6, strategy, |(b, k, c_bar, q), t| {
        let text = format!(
            "states = [\"x1\", \"x2\"]\nf = [\"-x1 + ({b:.3})*x2\", \"-({k:.3})*x2 + ({q:.3})*x1^2\"]\n[measure]\nnorm = \"2\"\nc_bar = {c_bar:.3}\n[region]\nx1 = [-1.0, 1.0]\nx2 = [-1.0, 1.0]\n"
        );
        let dir = std::env::temp_dir().join(format!("claims-metric-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(format!("m-{b:.3}-{k:.3}-{c_bar:.3}-{q}.toml"));
        std::fs::write(&file, &text).unwrap();
        let bin = env!("CARGO_BIN_EXE_contraction-lab");
        let out = std::process::Command::new(bin)
            .args([
                "metric",
                file.to_str().unwrap(),
                "--grid",
                "15",
                "--format",
                "json",
            ])
            .output()
            .unwrap();
        let code = out.status.code().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        if code == 0 {
            let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
            prop_assert_eq!(
                v["certificate"]["verdict"].as_str(),
                Some("certified"),
                "{}",
                stdout
            );
            prop_assert!(
                v["check_is"].as_str().unwrap().contains("sampled"),
                "{stdout}"
            );
            // The metric written is what a certificate run here certifies.
            let p: Vec<Vec<f64>> = serde_json::from_value(v["p"].clone()).unwrap();
            let mut sc = Scenario::from_toml(&text).unwrap();
            sc.measure.metric = Some(p);
            let sys = System::new(&sc).unwrap();
            let cert = certify(&sys, &CertifyOptions::default()).unwrap();
            prop_assert_eq!(cert.verdict, Verdict::Certified);
            let text_out = std::process::Command::new(bin)
                .args(["metric", file.to_str().unwrap(), "--grid", "15"])
                .output()
                .unwrap();
            let said = String::from_utf8_lossy(&text_out.stdout);
            prop_assert!(said.contains("(sampled, not proved)"), "{said}");
            prop_assert!(said.contains("certificate with this metric"), "{said}");
            t.count("exit 0: certified");
        } else {
            if !stdout.is_empty() {
                let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
                prop_assert_ne!(
                    v["certificate"]["verdict"].as_str(),
                    Some("certified"),
                    "exit {} with {}",
                    code,
                    stdout
                );
            }
            let err = String::from_utf8_lossy(&out.stderr);
            let v: Option<serde_json::Value> = serde_json::from_str(&stdout).ok();
            let verdict = v
                .as_ref()
                .and_then(|v| v["certificate"]["verdict"].as_str().map(str::to_string));
            let said: String = err.lines().next().unwrap_or("").chars().take(80).collect();
            t.count(format!(
                "exit {code} (certificate {}{})",
                verdict.unwrap_or_else(|| "not run".into()),
                if said.is_empty() {
                    String::new()
                } else {
                    format!("; {said}")
                }
            ));
        }
        let _ = std::fs::remove_file(&file);
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------
// 6. Other verdict-bearing outputs.

/// `certify --around` (the `BoxGrower`): the box it calls certified is, by a certificate run
/// here over that box and by a dense sampling of conditions 1 and 2 there; the invariance it
/// reports for that box is judged as in claim 1.
fn check_largest_box_claim(text: &str, t: &[f64]) -> Result<String, TestCaseError> {
    let Some((sc, sys)) = compile(text) else {
        return Ok("skipped: does not compile".into());
    };
    let region = sc.region_box();
    let centre = point_in(&region, t, None);
    let opts = CertifyOptions {
        max_depth: 24,
        max_boxes: 3000,
        time_limit_secs: 30.0,
        ..Default::default()
    };
    let found = match largest_box(Arc::new(sys), &centre, 4.0, opts.clone()) {
        Ok(f) => f,
        Err(e) => return Ok(format!("refused: {e}")),
    };
    if found.region.is_empty() {
        return Ok("no box".into());
    }
    let mut grown = sc.clone();
    for (name, r) in grown.states.clone().iter().zip(&found.region) {
        grown.region.insert(name.clone(), *r);
    }
    let gsys = System::new(&grown).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let cert = certify(&gsys, &opts).unwrap();
    prop_assert_eq!(
        cert.verdict,
        Verdict::Certified,
        "the grown box {:?}\n{}",
        found.region,
        text
    );
    let mut ev = gsys.evaluator();
    for x in grid(&found.region, per_axis(gsys.n, 3000)) {
        let h = ev.h_value(&x);
        for (acts, l) in [(h >= 0.0, Loop::Plus), (h <= 0.0, Loop::Minus)] {
            if acts {
                let mu = mu_at(&gsys, l, &x);
                prop_assert!(
                    mu <= -cert.rate + 1e-9,
                    "μ({l:?}) = {mu} at {x:?} in the grown box {:?}\n{text}",
                    found.region
                );
            }
        }
    }
    let inv = found
        .invariance
        .clone()
        .ok_or_else(|| TestCaseError::fail("no invariance"))?;
    let label = judge_invariance(text, &grown, &gsys, &inv, t)?;
    Ok(format!("box certified; invariance {label}"))
}

#[test]
fn claim_largest_certified_box() {
    let strategy = (
        scenario_of(false, true),
        proptest::collection::vec(0.2f64..0.8, 4),
    );
    run_claim(
        "certify --around (largest box)",
        12,
        strategy,
        |(text, t), tally| {
            let label = check_largest_box_claim(&text, &t)?;
            tally.count(label);
            Ok(())
        },
    );
}

/// `check` samples: when it says the conditions hold it says so ("sampled, not proved"),
/// in its exit 0; where `certify` finds a counterexample the point is on a real failure
/// `check` may miss, so only the wording is tested here.
#[test]
fn claim_check_says_its_verdict_is_sampled() {
    let dir = std::env::temp_dir().join(format!("claims-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("contracting.toml");
    std::fs::write(
        &file,
        "states = [\"x1\", \"x2\"]\nf = [\"-2*x1 + 0.3*sin(x2)\", \"-3*x2\"]\ng = [[\"0\"], [\"1\"]]\nu_plus = [\"-x2\"]\nswitching = \"x2 - 0.2\"\n[measure]\nnorm = \"inf\"\nc_bar = 1.0\n[region]\nx1 = [-1.0, 1.0]\nx2 = [-1.0, 1.0]\n",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_contraction-lab"))
        .args(["check", file.to_str().unwrap(), "--grid", "21"])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{said}");
    assert!(
        said.contains("all conditions hold at the grid's points (sampled, not proved"),
        "{said}"
    );
    let _ = std::fs::remove_file(&file);
}

// ---------------------------------------------------------------------------------------
// Regressions: every false claim the harness found, with its literal scenario.

/// The face x2 = −1.236 at x1 = −0.016: F⁻_2 = −0.69 points out, but F⁻_1 = −x1 +
/// 0.031·sqrt(x1) is undefined there (x1 < 0), so no solution starts at the point and it
/// cannot be a proved outward point ("a trajectory from there leaves" was false: the
/// simulator could not take a step). The counterexample must have the whole acting field
/// continuous at its point.
#[test]
fn regression_an_outward_point_needs_the_whole_field_defined() {
    let text = "states = [\"x1\", \"x2\"]\nf = [\"-(1.000)*x1 + (0.031)*(sqrt(x1 + (0.000)))\", \"-(1.000)*x2 + (0.031)*(1/(x1 + (0.000)))\"]\ng = [[\"0\"], [\"1\"]]\nu_plus = [\"-(0.000)*x2 + (0.000)*(sin(x1 + (0.000))*x1)\"]\nswitching = \"x2 - (0.000)\"\n[params]\np = 0.000\n[measure]\nnorm = \"1\"\nc_bar = 0.200\n[region]\nx1 = [-0.967, 1.517]\nx2 = [-1.236, 0.420]\n";
    let starts = [
        0.3245871156132964,
        0.6645724086198485,
        0.73208408694396,
        0.1227459738118675,
        0.6594997236918838,
        0.2487246408567228,
    ];
    let label = check_invariance_claim(text, &starts).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("{label}");
}

/// Undecided at the depth budget (the field's enclosure on the x2 faces straddles 0 down to
/// depth 10 while it is continuous and Lipschitz there): the verdict said nothing about why.
/// It now says the budget ran out.
#[test]
fn regression_an_undecided_invariance_says_why() {
    let text = "states = [\"x1\", \"x2\", \"x3\", \"x4\"]\nf = [\"-(2.767)*x1 + (0.330)*(sin(x1 + (0.341))*x4)\", \"-(2.767)*x2 + (0.330)*(p*x3)\", \"-(2.767)*x3 + (0.330)*((p + x2)^3)\", \"-(2.767)*x4 + (0.330)*(abs(x1 - x1))\"]\ng = [[\"0\"], [\"0\"], [\"0\"], [\"1\"]]\nu_plus = [\"-(5.566)*x4 + (0.364)*(p*x4^2)\"]\nswitching = \"x1 + x4 - (0.179)\"\n[params]\np = -0.520\n[measure]\nnorm = \"inf\"\nc_bar = 1.103\n[region]\nx1 = [-0.834, 1.551]\nx2 = [-0.068, 0.505]\nx3 = [-1.655, 1.155]\nx4 = [-0.757, 1.798]\n";
    let (sc, sys) = compile(text).unwrap();
    let inv = check_invariance(&sys, &sc.region_box(), 10, 30.0).unwrap();
    assert_eq!(inv.verdict, Verdict::Undecided, "{inv:?}");
    assert!(
        inv.notes.iter().any(|n| n.contains("budget ran out")),
        "{:?}",
        inv.notes
    );
    let label =
        check_invariance_claim(text, &[0.3, 0.6, 0.1, 0.9]).unwrap_or_else(|e| panic!("{e}"));
    assert!(label.starts_with("undecided"), "{label}");
}

#[path = "claims_params.rs"]
mod params;
