//! Exported controllers against the tool: the C is compiled with the system C compiler, the
//! Python run with python3, the Rust compiled with rustc, and each evaluates u(x) at a
//! thousand random points of C_d (both sides of Σ) to 1e-12 relative of the tool's value.

use contraction_lab::core::model::measure::NormKind;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use contraction_lab::core::design::codegen::{self, ControllerOptions, Lang};
use contraction_lab::core::model::reference::shipped;
use contraction_lab::core::model::scenario::Scenario;
use contraction_lab::core::model::system::{Field, System};
use contraction_lab::core::sim::transition;

fn workdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("cl-codegen-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A thousand points of C_d from a fixed LCG, with at least 20 on each side of Σ.
fn points(sys: &System, both_sides: bool) -> Vec<Vec<f64>> {
    let region = sys.scenario.region_box();
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let pts: Vec<Vec<f64>> = (0..1000)
        .map(|_| {
            region
                .iter()
                .map(|[lo, hi]| lo + (hi - lo) * next())
                .collect()
        })
        .collect();
    let mut ev = sys.evaluator();
    let plus = pts.iter().filter(|x| ev.h_value(x) > 0.0).count();
    assert!(
        !both_sides || (20..=980).contains(&plus),
        "{}: {plus} of 1000 points in S+; the test needs both sides",
        sys.scenario.name
    );
    pts
}

/// The tool's u(x): u⁺ where H > 0, u⁻ elsewhere, or the regularised blend.
fn tool_u(sys: &System, x: &[f64], eps: Option<f64>) -> Vec<f64> {
    let mut ev = sys.evaluator();
    let h = ev.h_value(x);
    let (mut up, mut um) = (vec![0.0; sys.m], vec![0.0; sys.m]);
    ev.input(Field::Plus, x, &mut up);
    ev.input(Field::Minus, x, &mut um);
    match eps {
        None => {
            if h > 0.0 {
                up
            } else {
                um
            }
        }
        Some(e) => {
            let phi = transition(h / e);
            let (wp, wm) = (0.5 * (1.0 + phi), 0.5 * (1.0 - phi));
            up.iter().zip(&um).map(|(p, m)| wp * p + wm * m).collect()
        }
    }
}

fn run(cmd: &mut Command, input: &str) -> String {
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("could not start {cmd:?}: {e}"));
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn compile(cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("could not start {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs the generated controller at every point (one line of numbers each) and returns u.
fn evaluate(lang: Lang, code: &str, n: usize, m: usize, dir: &Path, input: &str) -> String {
    match lang {
        Lang::C => {
            let src = format!(
                "{code}\n#include <stdio.h>\nint main(void) {{\n    double x[{n}], u[{m}];\n    for (;;) {{\n        for (int i = 0; i < {n}; i++) if (scanf(\"%lf\", &x[i]) != 1) return 0;\n        controller(x, u);\n        for (int j = 0; j < {m}; j++) printf(\"%.17g \", u[j]);\n        printf(\"\\n\");\n    }}\n}}\n"
            );
            std::fs::write(dir.join("c.c"), src).unwrap();
            compile(
                Command::new("cc")
                    .args(["-std=c99", "-Wall", "-Werror", "-O1", "-o"])
                    .arg(dir.join("c.bin"))
                    .arg(dir.join("c.c"))
                    .arg("-lm"),
            );
            run(&mut Command::new(dir.join("c.bin")), input)
        }
        Lang::Python => {
            std::fs::write(dir.join("controller.py"), code).unwrap();
            let driver = "import sys\nsys.path.insert(0, sys.argv[1])\nfrom controller import controller\nfor line in sys.stdin:\n    if line.strip():\n        print(' '.join(repr(v) for v in controller([float(t) for t in line.split()])))\n";
            run(Command::new("python3").args(["-c", driver]).arg(dir), input)
        }
        Lang::Rust => {
            let src = format!(
                "{code}\nfn main() {{\n    use std::io::BufRead;\n    for line in std::io::stdin().lock().lines() {{\n        let v: Vec<f64> = line.unwrap().split_whitespace().map(|t| t.parse().unwrap()).collect();\n        if v.len() != {n} {{ continue; }}\n        let x: [f64; {n}] = v.try_into().unwrap();\n        let u = controller(&x);\n        println!(\"{{}}\", u.iter().map(|v| format!(\"{{v:?}}\")).collect::<Vec<_>>().join(\" \"));\n    }}\n}}\n"
            );
            std::fs::write(dir.join("r.rs"), src).unwrap();
            compile(
                Command::new("rustc")
                    .args(["--edition", "2021", "-O", "-D", "warnings", "-o"])
                    .arg(dir.join("r.bin"))
                    .arg(dir.join("r.rs")),
            );
            run(&mut Command::new(dir.join("r.bin")), input)
        }
    }
}

fn agrees(sc: &Scenario, eps: Option<f64>, tag: &str) {
    agrees_at(sc, eps, tag, true);
}

fn agrees_at(sc: &Scenario, eps: Option<f64>, tag: &str, both_sides: bool) {
    agrees_also_at(sc, eps, tag, both_sides, &[]);
}

/// The random points and `extra` ones (exact zeros, domain edges).
fn agrees_also_at(
    sc: &Scenario,
    eps: Option<f64>,
    tag: &str,
    both_sides: bool,
    extra: &[Vec<f64>],
) {
    let sys = System::new(sc).unwrap();
    let mut pts = points(&sys, both_sides);
    pts.extend(extra.iter().cloned());
    let input: String = pts
        .iter()
        .map(|x| {
            x.iter()
                .map(|v| format!("{v:?}"))
                .collect::<Vec<_>>()
                .join(" ")
                + "\n"
        })
        .collect();
    let opts = ControllerOptions {
        regularized_eps: eps,
        ..ControllerOptions::default()
    };
    for lang in Lang::ALL {
        let code = codegen::controller(sc, lang, &opts).unwrap();
        let dir = workdir(&format!("{tag}-{}", lang.as_str()));
        let out = evaluate(lang, &code, sys.n, sys.m, &dir, &input);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(
            lines.len(),
            pts.len(),
            "{tag} {lang:?}: one answer per point"
        );
        for (x, line) in pts.iter().zip(lines) {
            let got: Vec<f64> = line
                .split_whitespace()
                .map(|t| match t {
                    "nan" | "NaN" | "-nan" => f64::NAN,
                    "inf" => f64::INFINITY,
                    "-inf" => f64::NEG_INFINITY,
                    t => t.parse().unwrap(),
                })
                .collect();
            let want = tool_u(&sys, x, eps);
            assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                let ok = (g.is_nan() && w.is_nan())
                    || g == w
                    || (g - w).abs() <= 1e-12 * g.abs().max(w.abs());
                assert!(
                    ok,
                    "{tag} {lang:?} at x = {x:?}: {g} vs the tool's {w}\n{code}"
                );
            }
        }
    }
}

#[test]
fn example1_controllers_agree_with_the_tool_in_c_python_and_rust() {
    agrees(&shipped("example1"), None, "ex1");
}

#[test]
fn the_three_state_controllers_agree_with_the_tool() {
    agrees(&shipped("three_state"), None, "three");
}

#[test]
fn every_shipped_scenario_that_has_a_closed_form_h_agrees() {
    for (stem, _) in contraction_lab::core::model::reference::SHIPPED {
        let sc = shipped(stem);
        if codegen::controller(&sc, Lang::C, &ControllerOptions::default()).is_err() {
            // Only the automatic μ2 H for n ≥ 3 has no closed form.
            assert!(sc.n() >= 3 && sc.measure.norm == NormKind::Two, "{stem}");
            continue;
        }
        // Some have Σ outside C_d (all of it S⁻, e.g. the weighted-norm example).
        agrees_at(&sc, None, stem, false);
    }
}

#[test]
fn the_regularised_law_agrees_with_the_tool() {
    agrees(&shipped("example1"), Some(0.5), "ex1-reg");
}

#[test]
fn every_operation_of_the_language_agrees_with_the_tool() {
    // Parameters, every function and the operators, with a typed H that is not the auto one.
    let mut sc = shipped("example1");
    sc.params.insert("k".into(), 2.5);
    sc.params.insert("w".into(), 0.3);
    sc.u_plus = Some(vec![
        "-k*x2 + sin(x1)*cos(x2) - tan(w*x1) + exp(-abs(x1)) + ln(1 + x2^2) + sqrt(abs(x1*x2)) \
         + sign(x1 - 1) + tanh(x2) + sinh(w*x1) - cosh(w*x2) + atan(x1) + sat(x2 - 3) \
         + atan2(x2, x1) + min(x1, x2) - max(x1, -x2) + x1^-2 + abs(x2)^1.5 + x1/(1 + x2^2)"
            .into(),
    ]);
    sc.u_minus = Some(vec!["w*x1 - k".into()]);
    sc.switching = "x2 - 2 + 0.1*sin(k*x1)".into();
    agrees(&sc, None, "ops");
}

#[test]
fn two_inputs_four_states_and_a_law_that_ignores_x_agree() {
    let sc = Scenario::from_toml(
        r#"
states = ["a", "b", "c", "d"]
inputs = ["u", "v"]
f = ["-a + 0.1*b", "-2*b + c*d", "-c", "-3*d + sin(a)"]
g = [["1", "0"], ["0", "1"], ["0.5", "0"], ["0", "0"]]
u_plus = ["-k*b", "-c^2"]
u_minus = ["0", "0.25"]
switching = "b - 0.2*a"
params = { k = 4.0 }
[measure]
norm = "inf"
c_bar = 0.5
[region]
a = [-1.0, 1.0]
b = [-1.0, 1.0]
c = [-1.0, 1.0]
d = [-1.0, 1.0]
"#,
    )
    .unwrap();
    agrees(&sc, None, "four");
    // A law that never reads x still compiles warning-free everywhere.
    let mut constant = sc.clone();
    constant.u_plus = Some(vec!["1".into(), "2".into()]);
    constant.u_minus = Some(vec!["-1".into(), "0".into()]);
    constant.switching = "1".into();
    agrees_at(&constant, None, "constant", false);
}

#[test]
fn nan_and_infinity_follow_the_tool() {
    // NaN through min/max, ±0 to negative powers, logs and roots of negatives, overflow.
    let mut sc = shipped("example1");
    sc.params.insert("k".into(), -10.0);
    sc.u_plus = Some(vec!["max(x1, sqrt(x2)) + min(ln(x2), x1)".into()]);
    sc.u_minus = Some(vec![
        "abs(x1)^(-0.5) + x1^-1 + exp(100*x2) + k*x2 + 0^(x1 - 20)".into(),
    ]);
    sc.switching = "x2 - 2".into();
    let extra: Vec<Vec<f64>> = vec![
        vec![0.0, 1.0],
        vec![-0.0, 1.0],
        vec![0.0, -1.0],
        vec![1.0, 0.0],
        vec![-3.0, -0.5],
        vec![0.0, 7.0],
        vec![-0.0, 2.0],
        vec![5.0, 2.0],
    ];
    agrees_also_at(&sc, None, "nan", true, &extra);
}

#[test]
fn bad_requests_are_refused_with_a_reason() {
    let mut sc = shipped("example1");
    sc.measure.norm = NormKind::Two;
    let three = {
        let mut s = shipped("three_state");
        s.measure.norm = NormKind::Two;
        s
    };
    assert!(codegen::controller(&sc, Lang::C, &ControllerOptions::default()).is_ok());
    let e = codegen::controller(&three, Lang::C, &ControllerOptions::default()).unwrap_err();
    assert!(e.to_string().contains("no closed form"), "{e}");
    let bad_name = ControllerOptions {
        name: "2fast".into(),
        ..ControllerOptions::default()
    };
    assert!(codegen::controller(&sc, Lang::Python, &bad_name).is_err());
    for reserved in [
        "double", "fn", "def", "x", "p_k", "t12", "x3", "math", "sin", "len",
    ] {
        let opts = ControllerOptions {
            name: reserved.into(),
            ..ControllerOptions::default()
        };
        assert!(
            codegen::controller(&sc, Lang::C, &opts).is_err(),
            "{reserved}"
        );
    }
    // Header text with line breaks and @ stays in the comment.
    let mut odd = shipped("example1");
    odd.name = "rig @p3 @é\nsecond line".into();
    odd.switching = "x2 -\n 2".into();
    for lang in Lang::ALL {
        let code = codegen::controller(&odd, lang, &ControllerOptions::default()).unwrap();
        assert!(code.contains("rig @p3 @é second line"), "{code}");
    }
    sc.u_plus = Some(vec!["x1 +".into()]);
    assert!(codegen::controller(&sc, Lang::Rust, &ControllerOptions::default()).is_err());
}
