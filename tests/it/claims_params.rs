//! No nominal-only claim on a scenario with uncertain parameters: on a plant whose nominal
//! value passes and another value in its range fails, `check` fails and names that value,
//! and every command computed at the nominal values says so in its text and its JSON.

use std::process::Command;

/// ẋ1 = −a·x1 + 0.5·x2, ẋ2 = −2·x2 under μ∞ with c̄ = 1: row 1 gives −a + 0.5 ≤ −1, so
/// a ≥ 1.5 holds (the nominal a = 3) and a ∈ [0.5, 1.5) fails.
const RANGED: &str = r#"
name = "ranged"
states = ["x1", "x2"]
f = ["-a*x1 + 0.5*x2", "-2*x2"]
g = [["0"], ["1"]]
[params]
a = { value = 3.0, range = [0.5, 4.0] }
[measure]
norm = "inf"
c_bar = 1.0
[region]
x1 = [-1.0, 1.0]
x2 = [-1.0, 1.0]
"#;

fn scenario(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("contraction-lab-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_contraction-lab"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn json(args: &[&str]) -> serde_json::Value {
    let (_, out, err) = run(args);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}\n{out}\n{err}"))
}

/// The JSON's nominal qualifier: "parameters": "nominal" and a = 3.
fn assert_nominal(v: &serde_json::Value, what: &str) {
    assert_eq!(v["parameters"], "nominal", "{what}: {v}");
    assert_eq!(v["parameter_values"]["a"], 3.0, "{what}: {v}");
}

const NOMINAL_TEXT: &str = "at the nominal parameter values a = 3";

#[test]
fn check_takes_the_worst_over_the_parameter_range() {
    let s = scenario("ranged.toml", RANGED);
    // At the nominal value alone the conditions hold…
    let fixed = scenario(
        "fixed.toml",
        &RANGED.replace("{ value = 3.0, range = [0.5, 4.0] }", "3.0"),
    );
    let (code, out, _) = run(&["check", &fixed, "--grid", "21"]);
    assert_eq!(code, 0, "{out}");
    // …over the range they do not, and the failing value is named.
    let (code, out, _) = run(&["check", &s, "--grid", "21"]);
    assert_eq!(code, 1, "{out}");
    assert!(!out.contains("all conditions hold"), "{out}");
    assert!(out.contains("with a = 0.5"), "{out}");
    assert!(out.contains("parameter samples"), "{out}");
    let v = json(&["check", &s, "--grid", "21", "--format", "json"]);
    assert_eq!(v["holds"], false);
    assert_eq!(v["conditions"][1]["holds"], false);
    assert_eq!(v["conditions"][1]["worst_params"]["a"], 0.5, "{v}");
    assert!(v["parameter_samples"].as_u64().unwrap() >= 3, "{v}");
    assert!(v["evidence"].as_str().unwrap().contains("(x, p)"), "{v}");
    // Without ranges the JSON keeps its shape: no parameter fields.
    let v = json(&["check", &fixed, "--grid", "21", "--format", "json"]);
    assert_eq!(v["parameter_samples"], 0);
    assert!(v["conditions"][1].get("worst_params").is_none(), "{v}");
}

#[test]
fn synthesize_and_metric_say_what_their_checks_sampled() {
    let s = scenario("ranged.toml", RANGED);
    let (_, out, _) = run(&["synthesize", &s]);
    assert!(out.contains("parameter samples of P"), "{out}");
    assert!(
        out.contains("\"a\": 0.5"),
        "the failing value is named: {out}"
    );
    let (_, out, _) = run(&["metric", &s]);
    assert!(out.contains(NOMINAL_TEXT), "the design's samples: {out}");
    assert!(out.contains("parameter samples of P"), "the check: {out}");
    let v = json(&["metric", &s, "--format", "json"]);
    assert_nominal(&v, "metric");
    assert!(
        v["check_is"]
            .as_str()
            .unwrap()
            .contains("parameter samples"),
        "{v}"
    );
}

#[test]
fn nominal_commands_carry_their_qualifier() {
    let s = scenario("ranged.toml", RANGED);
    let (_, out, _) = run(&["weights", &s, "--grid", "21"]);
    assert!(out.contains(NOMINAL_TEXT), "weights: {out}");
    assert_nominal(
        &json(&["weights", &s, "--grid", "21", "--format", "json"]),
        "weights",
    );
    let (_, out, _) = run(&["measure", &s, "--at", "0,0", "--format", "text"]);
    assert!(out.contains(NOMINAL_TEXT), "measure: {out}");
    assert_nominal(&json(&["measure", &s, "--at", "0,0"]), "measure");
    assert_nominal(&json(&["map", &s]), "map");
    let (_, out, _) = run(&["jacobian", &s]);
    assert!(
        out.contains(&format!("∂f/∂x {NOMINAL_TEXT}")),
        "jacobian: {out}"
    );
    assert!(out.contains("a ∈ [0.5, 4]"), "jacobian: {out}");
    assert_nominal(&json(&["simulate", &s, "--x0", "0.5,0.5"]), "simulate");
    let (_, _, err) = run(&["simulate", &s, "--x0", "0.5,0.5", "--format", "csv"]);
    assert!(err.contains(NOMINAL_TEXT), "simulate csv: {err}");
    let (_, out, _) = run(&["export", &s, "--lang", "python", "--certify-secs", "1"]);
    assert!(
        out.contains("the controller (u±, H) uses the nominal parameter values a = 3"),
        "export: {out}"
    );
    assert!(
        out.contains("a = 0.5"),
        "the counterexample's parameter value: {out}"
    );
    let dir = std::env::temp_dir().join(format!(
        "contraction-lab-params-report-{}",
        std::process::id()
    ));
    let dir = dir.display().to_string();
    let v = json(&["report", &s, "--out", &dir, "--certify-secs", "0.5"]);
    assert_nominal(&v, "report");
    let html = std::fs::read_to_string(format!("{dir}/report.html")).unwrap();
    assert!(
        html.contains("at the nominal parameter values a = 3"),
        "report"
    );
    assert!(html.contains("parameter samples of P"), "report");
    assert!(html.contains("condition fails with a = 0.5"), "report");
}
