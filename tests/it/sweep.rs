//! The parameter plane against systems whose feasible parameter set is known in closed
//! form: every certified cell lies inside the true set, every counterexample is real (μ
//! re-evaluated in f64 at the reported state and parameter values), the certified cells
//! cover ≥ 90% of the true set's area at 32² cells, and no proved rate exceeds the true
//! one. Then threads, shards and merges against one run, byte for byte.

use std::process::Command;

use contraction_lab::core::model::param::Param;
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::system::{Loop, System};
use contraction_lab::core::verify::certify::{CertifyOptions, Verdict, certify};
use contraction_lab::core::verify::sweep::{Sweep, SweepSpec, edge};

/// A known system: its scenario, the true rate at (x, y) in the plane (≤ 0: infeasible at
/// the required rate c̄ = 1 — the rate needed is 1, so feasible ⇔ rate ≥ 1).
struct Known {
    scenario: &'static str,
    x: &'static str,
    y: &'static str,
    /// The true contraction rate of the plant at (px, py): −max μ over C_d (the controller
    /// keeps S⁻ = C_d).
    rate: fn(f64, f64) -> f64,
}

/// Linear ẋ = A(a, b)x with μ∞: rows −a + |b| and −2, so the rate is min(a − |b|, 2) and
/// the feasible set {|b| ≤ a − 1} is a polytope in (a, b).
const LINEAR_INF: Known = Known {
    scenario: r#"
states = ["x1", "x2"]
f = ["-a*x1 + b*x2", "-2*x2"]
g = [["0"], ["1"]]
[params]
a = { value = 3.0, range = [0.5, 4.0] }
b = { value = 0.0, range = [-2.0, 2.0] }
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    x: "a",
    y: "b",
    rate: |a, b| (a - b.abs()).min(2.0),
};

/// Linear with μ1 (columns): column 1 is −a + |b|, column 2 is −k + |0.5|, so the rate is
/// min(a − |b|, k − 0.5) over (a, k) with b = 1: the feasible set is the quadrant
/// {a ≥ 2, k ≥ 1.5}.
const LINEAR_ONE: Known = Known {
    scenario: r#"
states = ["x1", "x2"]
f = ["-a*x1 + 0.5*x2", "b*x1 - k*x2"]
g = [["0"], ["1"]]
[params]
a = { value = 3.0, range = [1.0, 4.0] }
b = 1.0
k = { value = 3.0, range = [0.5, 3.0] }
[measure]
norm = "1"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    x: "a",
    y: "k",
    rate: |a, k| (a - 1.0).min(k - 0.5),
};

/// Nonlinear: ẋ1 = −a x1 + tanh(x2), ẋ2 = −k x2 − x2³ with μ∞: rows −a + sech²(x2) ≤ −a + 1
/// (equality at x2 = 0) and −k − 3x2² ≤ −k (equality at 0): the rate is min(a − 1, k).
const NONLINEAR: Known = Known {
    scenario: r#"
states = ["x1", "x2"]
f = ["-a*x1 + tanh(x2)", "-k*x2 - x2^3"]
g = [["0"], ["1"]]
switching = "-1"
[params]
a = { value = 3.0, range = [0.5, 4.0] }
k = { value = 2.0, range = [0.0, 3.0] }
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#,
    x: "a",
    y: "k",
    rate: |a, k| (a - 1.0).min(k),
};

/// The true rate's minimum over a cell, from a fine grid of the cell (the functions above
/// are piecewise linear in the parameters: their minimum is at a corner or a kink, which
/// the 21² grid includes for these ranges to within its spacing; corners are exact).
fn true_min_rate(k: &Known, xr: [f64; 2], yr: [f64; 2]) -> f64 {
    let mut m = f64::INFINITY;
    for s in 0..=20 {
        for t in 0..=20 {
            let x = xr[0] + (xr[1] - xr[0]) * s as f64 / 20.0;
            let y = yr[0] + (yr[1] - yr[0]) * t as f64 / 20.0;
            m = m.min((k.rate)(x, y));
        }
    }
    m
}

fn check_known(k: &Known, cells: usize) {
    let sc = Scenario::from_toml(k.scenario).unwrap();
    let mut sweep = Sweep::new(&sc, SweepSpec::new(k.x, k.y, cells)).unwrap();
    sweep.run();
    let r = sweep.result();
    let sys = sweep.system();
    let mut ev = sys.evaluator();
    let (mut true_area, mut certified_area) = (0.0, 0.0);
    let fine = 200;
    for s in 0..fine {
        for t in 0..fine {
            let x = r.x_range[0] + (r.x_range[1] - r.x_range[0]) * (s as f64 + 0.5) / fine as f64;
            let y = r.y_range[0] + (r.y_range[1] - r.y_range[0]) * (t as f64 + 0.5) / fine as f64;
            if (k.rate)(x, y) >= 1.0 {
                true_area += 1.0;
            }
        }
    }
    for j in 0..cells {
        for i in 0..cells {
            let xr = [edge(r.x_range, i, cells), edge(r.x_range, i + 1, cells)];
            let yr = [edge(r.y_range, j, cells), edge(r.y_range, j + 1, cells)];
            let truth = true_min_rate(k, xr, yr);
            let area = (xr[1] - xr[0]) * (yr[1] - yr[0]) * (fine * fine) as f64
                / ((r.x_range[1] - r.x_range[0]) * (r.y_range[1] - r.y_range[0]));
            match r.verdict[j][i].unwrap() {
                Verdict::Certified => {
                    assert!(
                        truth >= 1.0 - 1e-6,
                        "cell ({i}, {j}) certified, true rate {truth}"
                    );
                    certified_area += area;
                }
                Verdict::Counterexample => {
                    let c = sweep.decide(j * cells + i).counterexample.unwrap();
                    ev.set_params(&c.params);
                    let l = if c.condition == 1 {
                        Loop::Plus
                    } else {
                        Loop::Minus
                    };
                    let mu = ev.mu(l, &c.x);
                    assert!(mu > c.limit, "cell ({i}, {j}): {c:?} gives μ = {mu}");
                }
                Verdict::Undecided => {}
            }
            if let Some(rate) = r.rate[j][i] {
                assert!(
                    rate <= truth + 1e-9,
                    "cell ({i}, {j}): rate {rate} > true {truth}"
                );
                let gap = r.rate_gap[j][i].unwrap();
                assert!(
                    rate + gap >= truth - 1e-9,
                    "cell ({i}, {j}): the gap misses the truth"
                );
            }
        }
    }
    let cover = certified_area / true_area;
    eprintln!(
        "{}: {cover:.3} of the true set certified at {cells}²",
        k.scenario.lines().nth(2).unwrap_or("")
    );
    assert!(cover >= 0.9, "certified cover {cover}");
}

#[test]
fn a_linear_system_with_mu_inf_gets_its_polytope() {
    check_known(&LINEAR_INF, 32);
}

#[test]
fn a_linear_system_with_mu_one_gets_its_quadrant() {
    check_known(&LINEAR_ONE, 32);
}

#[test]
fn a_nonlinear_system_gets_its_quadrant() {
    check_known(&NONLINEAR, 32);
}

#[test]
fn a_certificate_over_p_names_the_parameters_of_its_counterexample() {
    let mut sc = Scenario::from_toml(LINEAR_INF.scenario).unwrap();
    sc.params
        .insert("b".into(), Param::uncertain(0.0, [0.0, 3.0]));
    let sys = System::new(&sc).unwrap();
    let c = certify(&sys, &CertifyOptions::default()).unwrap();
    assert_eq!(c.verdict, Verdict::Counterexample);
    let cx = c.counterexample.clone().unwrap();
    assert_eq!(cx.params.len(), 2);
    let mut ev = sys.evaluator();
    ev.set_params(&cx.params);
    assert!(ev.mu(Loop::Minus, &cx.x) > cx.limit);
    assert!(c.parameter_qualifier().contains("b in [0, 3]"));
    // Narrowed to the feasible part, it is a proof for every value.
    sc.params
        .insert("a".into(), Param::uncertain(3.0, [2.5, 4.0]));
    sc.params
        .insert("b".into(), Param::uncertain(0.0, [-1.4, 1.4]));
    let c = certify(&System::new(&sc).unwrap(), &CertifyOptions::default()).unwrap();
    assert_eq!(c.verdict, Verdict::Certified);
}

#[test]
fn threads_and_cell_by_cell_agree() {
    let sc = Scenario::from_toml(NONLINEAR.scenario).unwrap();
    let spec = SweepSpec::new("a", "k", 6);
    let mut all = Sweep::new(&sc, spec.clone()).unwrap();
    all.run();
    let mut one = Sweep::new(&sc, spec).unwrap();
    let mut seen = 0;
    while !one.is_done() {
        seen += one.advance(0.0).len();
    }
    assert_eq!(seen, 36);
    assert_eq!(all.result(), one.result());
}

#[test]
fn shards_run_in_parallel_and_merged_equal_one_run_byte_for_byte() {
    let dir = std::env::temp_dir().join(format!("sweep-shards-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("nl.toml");
    std::fs::write(&scenario, NONLINEAR.scenario).unwrap();
    let bin = env!("CARGO_BIN_EXE_contraction-lab");
    let sweep = format!(
        "{bin} sweep {} --x a --y k --cells 8 --format json",
        scenario.display()
    );
    let script = format!(
        "cd {d} && {sweep} > single.json && printf '1/2\\n2/2\\n' | xargs -P 2 -I{{}} sh -c '{sweep} --shard {{}} > part_$(echo {{}} | tr / _).json' && {bin} sweep --merge part_1_2.json part_2_2.json --format json > merged.json",
        d = dir.display()
    );
    let status = Command::new("sh").arg("-c").arg(&script).status().unwrap();
    assert!(status.success(), "{script}");
    let single = std::fs::read(dir.join("single.json")).unwrap();
    let merged = std::fs::read(dir.join("merged.json")).unwrap();
    assert_eq!(single, merged);
    let part = std::fs::read_to_string(dir.join("part_1_2.json")).unwrap();
    assert!(part.contains("\"shard\": \"1/2\"") && part.contains("null"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_sweeps_are_input_errors() {
    let dir = std::env::temp_dir().join(format!("sweep-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("lin.toml");
    std::fs::write(&scenario, LINEAR_INF.scenario).unwrap();
    let bin = env!("CARGO_BIN_EXE_contraction-lab");
    let s = scenario.to_str().unwrap();
    for args in [
        vec!["sweep", s, "--x", "a", "--y", "nope"],
        vec!["sweep", s, "--x", "a", "--y", "a"],
        vec!["sweep", s, "--x", "a", "--y", "b", "--cells", "0"],
        vec!["sweep", s, "--x", "a", "--y", "b", "--x-range", "2,1"],
        vec!["sweep", s, "--x", "a", "--y", "b", "--shard", "3/2"],
        vec!["sweep", "--merge", s],
    ] {
        let out = Command::new(bin).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
    let bad = LINEAR_INF.scenario.replace("[0.5, 4.0]", "[4.0, 0.5]");
    std::fs::write(&scenario, bad).unwrap();
    let out = Command::new(bin).args(["certify", s]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("parameter `a`"));
    let _ = std::fs::remove_dir_all(&dir);
}
