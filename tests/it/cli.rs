//! The CLI contract: names, JSON shapes and exit codes other tools rely on.

use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_contraction-lab"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

const EX1: &str = "assets/scenarios/example1.toml";
const EX2: &str = "assets/scenarios/example2.toml";

fn temp_scenario(name: &str, text: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("contraction-lab-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn check_example1_json_holds_with_exit_0() {
    let (code, out, _) = run(&["check", EX1, "--format", "json", "--grid", "101"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["holds"], true);
    // A sampled verdict says so in the JSON too.
    assert!(v["evidence"].as_str().unwrap().contains("sampled"), "{v}");
    assert!((v["rate"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    let conds = v["conditions"].as_array().unwrap();
    assert_eq!(conds.len(), 3);
    for (i, c) in conds.iter().enumerate() {
        assert_eq!(c["id"], i + 1);
        assert_eq!(c["holds"], true);
        assert!(c["worst"].is_number());
        assert!(c["at"].is_array());
    }
}

#[test]
fn check_fails_with_exit_1_under_mu_inf() {
    let (code, out, _) = run(&[
        "check", EX1, "--norm", "inf", "--format", "json", "--grid", "61",
    ]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["holds"], false);
    assert_eq!(v["conditions"][2]["holds"], false);
}

#[test]
fn check_example2_holds() {
    let (code, _, _) = run(&["check", EX2, "--grid", "101"]);
    assert_eq!(code, 0);
}

#[test]
fn measure_reports_the_point() {
    let (code, out, _) = run(&["measure", EX1, "--at", "1,3"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["norm"], "1");
    assert!((v["mu_open_loop"].as_f64().unwrap() - 0.0).abs() < 1e-12);
    assert!((v["mu_plus"].as_f64().unwrap() + 4.0).abs() < 1e-12);
    assert!((v["H"].as_f64().unwrap() - 2.0).abs() < 1e-12);
    assert_eq!(v["region"], "S+");
    assert_eq!(v["jacobian_plus"][1][1].as_f64().unwrap(), -20.0);
    assert_eq!(v["jacobian_open_loop"].as_array().unwrap().len(), 2);
}

#[test]
fn map_writes_row_major_little_endian_values() {
    let out_file = std::env::temp_dir().join(format!("cl-map-{}.bin", std::process::id()));
    let (code, out, err) = run(&[
        "map",
        EX1,
        "--grid",
        "11,6",
        "--out",
        out_file.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["nx"], 11);
    assert_eq!(v["ny"], 6);
    assert!(v["elapsed_secs"].as_f64().unwrap() >= 0.0);
    let bytes = std::fs::read(&out_file).unwrap();
    assert_eq!(bytes.len(), 11 * 6 * 8);
    let vals: Vec<f64> = bytes
        .chunks(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    for iy in 0..6 {
        let x2 = -10.0 + iy as f64 * 17.0 / 5.0;
        for ix in 0..11 {
            assert!((vals[iy * 11 + ix] - f64::max(-4.0, 2.0 * x2 - 6.0)).abs() < 1e-12);
        }
    }
    // S⁺ = {x2 > 2}: rows with x2 ∈ {3.6, 7} of 6.
    assert!((v["fraction_s_plus"].as_f64().unwrap() - 2.0 / 6.0).abs() < 1e-12);
}

#[test]
fn simulate_json_shape_and_paper_pair() {
    let (code, out, err) = run(&["simulate", EX1, "--dt", "0.1"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let trajs = v["trajectories"].as_array().unwrap();
    assert_eq!(trajs.len(), 2);
    let t0 = &trajs[0];
    assert_eq!(t0["initial"][1], 4.0);
    assert_eq!(t0["t"].as_array().unwrap().len(), 31);
    assert_eq!(t0["termination"]["kind"], "completed");
    assert_eq!(t0["events"][0]["kind"], "crossing");
    assert!((t0["events"][0]["t"].as_f64().unwrap() - 0.030006098).abs() < 1e-8);
    assert!(t0["stats"]["steps"].as_u64().unwrap() > 0);
    assert!(t0["effort"].as_f64().unwrap() > 0.0);
    assert_eq!(v["distance"]["norm"], "1");
    assert_eq!(v["bound"]["K"], 1.0);
    assert!(v["bound"]["violated_at"].is_null());
}

#[test]
fn simulate_csv_with_x0_only() {
    let (code, out, _) = run(&[
        "simulate", EX1, "--x0", "1,4", "--t-end", "1", "--dt", "0.5", "--format", "csv",
    ]);
    assert_eq!(code, 0);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "t,x1,x2");
    assert_eq!(lines.len(), 4);
}

#[test]
fn simulate_blowup_exits_3_with_reason() {
    let p = temp_scenario("blowup.toml", "states = [\"x\"]\nf = [\"x^2\"]\n");
    let (code, out, _) = run(&["simulate", p.to_str().unwrap(), "--x0", "1", "--t-end", "2"]);
    assert_eq!(code, 3);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["trajectories"][0]["termination"]["kind"], "blowup");
}

#[test]
fn bad_input_exits_2_with_a_located_message_and_no_panic() {
    let cases = [
        (
            "bad_expr.toml",
            "states = [\"x1\", \"x2\"]\nf = [\"-4*x1\", \"x2^2 - 6*x3\"]\n",
            "unknown name `x3`",
        ),
        (
            "bad_paren.toml",
            "states = [\"x1\"]\nf = [\"sin((x1)\"]\n",
            "expected `)`",
        ),
        (
            "bad_g.toml",
            "states = [\"x1\", \"x2\"]\nf = [\"x1\", \"x2\"]\ng = [[\"1\"]]\n",
            "n×m",
        ),
        (
            "bad_u.toml",
            "states = [\"x1\"]\nf = [\"x1\"]\nu_plus = [\"1\", \"2\"]\n",
            "u_plus",
        ),
        (
            "bad_field.toml",
            "states = [\"x1\"]\nf = [\"x1\"]\ncolour = 3\n",
            "colour",
        ),
        (
            "bad_metric.toml",
            "states = [\"x1\", \"x2\"]\nf = [\"x1\", \"x2\"]\n[measure]\nnorm = \"2\"\nmetric = [[1.0, 2.0], [2.0, 1.0]]\n",
            "positive definite",
        ),
        (
            "bad_w.toml",
            "states = [\"x1\", \"x2\"]\nf = [\"x1\", \"x2\"]\n[measure]\nweights = [1.0, 0.0]\n",
            "invertible",
        ),
        (
            "bad_region.toml",
            "states = [\"x1\"]\nf = [\"x1\"]\n[region]\nx1 = [1.0, -1.0]\n",
            "empty",
        ),
    ];
    for (name, text, needle) in cases {
        let p = temp_scenario(name, text);
        let (code, _, err) = run(&["check", p.to_str().unwrap()]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
        assert_eq!(err.matches("error:").count(), 1, "printed once: {err}");
    }
    let (code, _, err) = run(&["measure", EX1, "--at", "1"]);
    assert_eq!(code, 2, "{err}");
    let (code, _, _) = run(&["check", "does/not/exist.toml"]);
    assert_eq!(code, 2);
}

#[test]
fn jacobian_prints_symbolic_matrices() {
    let (code, out, _) = run(&["jacobian", EX1]);
    assert_eq!(code, 0);
    assert!(out.contains("2*x2 - 26"), "{out}");
    assert!(out.contains("2*x2 - 6"), "{out}");
}

#[test]
fn render_writes_pngs_of_the_requested_size_and_a_manifest() {
    let out = std::env::temp_dir().join(format!("cl-cli-render-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let (code, stdout, err) = run(&[
        "render",
        EX1,
        "--out",
        out.to_str().unwrap(),
        "--views",
        "heatmap,decay",
        "--width",
        "400",
        "--height",
        "300",
        "--scale",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    let manifest: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(manifest["scenario"], "Example 1 — di Bernardo & Fiore");
    assert_eq!(manifest["size_px"][0], 800);
    for v in ["heatmap", "decay"] {
        let bytes = std::fs::read(out.join(format!("{v}.png"))).unwrap();
        // PNG header: width and height are big-endian u32 at bytes 16..24.
        assert_eq!(&bytes[1..4], b"PNG");
        assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 800);
        assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 600);
        assert!(out.join(format!("{v}.csv")).exists());
    }
    assert!(!out.join("phase.png").exists());
    let (code, _, err) = run(&[
        "render",
        EX1,
        "--out",
        out.to_str().unwrap(),
        "--views",
        "bogus",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown view"), "{err}");
}

#[test]
fn render_without_an_adapter_exits_69_and_names_the_package() {
    let out = std::env::temp_dir().join(format!("cl-cli-noadapter-{}", std::process::id()));
    let o = bin()
        .args([
            "render",
            EX1,
            "--out",
            out.to_str().unwrap(),
            "--views",
            "heatmap",
        ])
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", "/nonexistent-icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent-icd.json")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    // Its own exit reason (EX_UNAVAILABLE), not "bad input" (2): issue #13.
    assert_eq!(o.status.code(), Some(69), "{err}");
    assert!(err.contains("mesa-vulkan-drivers"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn certify_example1_json_is_certified_with_exit_0() {
    let (code, out, err) = run(&["certify", EX1, "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["verdict"], "certified");
    assert!(v["counterexample"].is_null());
    assert!(v["boxes"]["certified"].as_u64().unwrap() > 0);
    assert_eq!(v["boxes"]["undecided"], 0);
    assert!(v["elapsed_secs"].as_f64().unwrap() >= 0.0);
    assert!((v["rate"].as_f64().unwrap() - (2.0 - 1e-6)).abs() < 1e-12);
}

#[test]
fn certify_gain_five_finds_a_counterexample_with_exit_1() {
    let text = std::fs::read_to_string(EX1)
        .unwrap()
        .replace("u_plus = [\"-10*x2\"]", "u_plus = [\"-5*x2\"]");
    let p = temp_scenario("ex1_gain5.toml", &text);
    let (code, out, _) = run(&["certify", p.to_str().unwrap(), "--format", "json"]);
    assert_eq!(code, 1);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["verdict"], "counterexample");
    let x = v["counterexample"].as_array().unwrap();
    assert_eq!(x.len(), 2);
    assert!(x[1].as_f64().unwrap() > 4.5);
}

#[test]
fn certify_of_a_jumping_field_is_undecided_with_exit_3_and_says_why() {
    // sign(x1) has the a.e. derivative 0, so ∂f/∂x would look contracting: the jump itself
    // must keep the boxes along x1 = 0 undecided.
    let text = std::fs::read_to_string(EX1)
        .unwrap()
        .replace("\"-4*x1\"", "\"-4*x1 + 0.5*sign(x1)\"");
    assert!(text.contains("sign(x1)"));
    let p = temp_scenario("ex1_sign.toml", &text);
    let (code, out, _) = run(&["certify", p.to_str().unwrap(), "--format", "json"]);
    assert_eq!(code, 3, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["verdict"], "undecided");
    assert!(v["boxes"]["undecided"].as_u64().unwrap() > 0);
    assert!(out.contains("jump"), "{out}");
}

#[test]
fn synthesize_example1_on_x2_prints_the_papers_gain() {
    let (code, out, err) = run(&["synthesize", EX1, "--basis", "x2", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["u_plus"][0], "-10*x2");
    assert!((v["theta"][0][0].as_f64().unwrap() + 10.0).abs() < 1e-9);
    assert_eq!(v["holds_on_grid"], true);
    assert_eq!(v["certificate"]["verdict"], "certified");
    let (code, out, _) = run(&["synthesize", EX1, "--basis", "x2", "--format", "toml"]);
    assert_eq!(code, 0);
    assert_eq!(out.trim(), "u_plus = [\"-10*x2\"]");
}

#[test]
fn synthesize_write_updates_the_scenario_and_the_result_certifies() {
    let text = std::fs::read_to_string(EX2)
        .unwrap()
        .replace("u_plus = [\"-x2^2\"]", "u_plus = [\"0\"]");
    let p = temp_scenario("ex2_design.toml", &text);
    let ps = p.to_str().unwrap();
    let (code, _, err) = run(&["certify", ps]);
    assert_eq!(code, 1, "u⁺ = 0 must fail: {err}");
    let (code, _, err) = run(&[
        "synthesize",
        ps,
        "--objective",
        "sum-abs",
        "--write",
        "--no-certify",
    ]);
    assert_eq!(code, 0, "{err}");
    let written = std::fs::read_to_string(&p).unwrap();
    assert!(written.contains("u_plus = [\"-0.96*x2^2\"]"), "{written}");
    let (code, _, err) = run(&["certify", ps]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn synthesize_two_norm_limits_and_bad_bases() {
    // μ2 in n = 3 is an LMI solved by cutting planes; with the automatic H no law is
    // certified (∇H is not along g, so condition 3 asks u⁺ = 0 on the curved Σ, and the
    // certifier has no closed form of λmax for n = 3): exit 1, with the reason said.
    let (code, out, err) = run(&[
        "synthesize",
        "assets/scenarios/three_state.toml",
        "--norm",
        "2",
    ]);
    assert_eq!(code, 1, "{out}{err}");
    let said = format!("{out}{err}");
    assert!(
        said.contains("type an H") || said.contains("type H") || said.contains("infeasible"),
        "{said}"
    );
    // With H typed (∇H ∥ g) the same system gets a certified 2-norm law.
    let (code, out, err) = run(&[
        "synthesize",
        "assets/scenarios/three_state_two_norm.toml",
        "--basis",
        "monomials:1",
        "--margin",
        "0.05",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("certified"), "{out}");
    // μ2 in n = 2 is a cone program; for Example 1 condition 3 (μ2 of g u⁺ ∇Hᵀ is
    // |u⁺|(√5 − 2) > 0 unless u⁺ = 0 on Σ) and condition 1 conflict: infeasible, exit 1.
    let (code, _, err) = run(&["synthesize", EX1, "--norm", "2", "--basis", "x2"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("infeasible"), "{err}");
    let (code, _, err) = run(&["synthesize", EX1, "--basis", "x2, x3"]);
    assert_eq!(code, 2);
    assert!(err.contains("x3"), "{err}");
}

#[test]
fn non_finite_inputs_are_bad_input_with_the_field_named() {
    let text = std::fs::read_to_string(EX1).unwrap();
    let wide = text.replace("x1 = [-10.0, 10.0]", "x1 = [-1e308, 1e308]");
    assert_ne!(wide, text);
    let p = temp_scenario("wide.toml", &wide);
    for cmd in ["check", "certify", "synthesize", "weights"] {
        let (code, _, err) = run(&[cmd, p.to_str().unwrap()]);
        assert_eq!(code, 2, "{cmd}: {err}");
        assert!(
            err.contains("x1") && err.contains("overflows"),
            "{cmd}: {err}"
        );
    }
    let nan_pair = text.replace("x0 = [1.0, 4.0]", "x0 = [nan, 4.0]");
    assert_ne!(nan_pair, text);
    let p = temp_scenario("nan_pair.toml", &nan_pair);
    let (code, _, err) = run(&["simulate", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pairs"), "{err}");
}

#[test]
fn a_closed_pipe_ends_quietly_without_a_panic() {
    use std::io::Read;
    let mut child = bin()
        .args([
            "simulate", EX1, "--x0", "1,4", "--format", "csv", "--t-end", "50", "--dt", "1e-4",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 16];
    child
        .stdout
        .as_mut()
        .unwrap()
        .read_exact(&mut first)
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(141), "{err}");
}

#[test]
fn export_writes_a_controller_with_the_verdict_and_refuses_bad_requests_with_exit_2() {
    let (code, out, err) = run(&["export", EX1, "--lang", "python", "--certify-secs", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("def controller(x):"));
    assert!(out.contains("# certificate: CERTIFIED on C_d"), "{out}");
    assert!(out.contains("# generated on 20"));
    let file = std::env::temp_dir().join(format!("cl-export-{}.c", std::process::id()));
    let (code, _, err) = run(&[
        "export",
        EX1,
        "--lang",
        "c",
        "--no-certify",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        std::fs::read_to_string(&file)
            .unwrap()
            .contains("void controller(const double *x, double *u)")
    );
    let (code, _, err) = run(&["export", EX1, "--lang", "fortran"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("fortran"), "{err}");
    let broken = temp_scenario(
        "broken-export.toml",
        &std::fs::read_to_string(EX1)
            .unwrap()
            .replace("-10*x2", "-10*x9"),
    );
    let (code, _, err) = run(&["export", broken.to_str().unwrap(), "--lang", "rust"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("x9"), "{err}");
    let (code, _, err) = run(&["export", EX1, "--lang", "c", "--name", "9lives"]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn report_writes_one_offline_html_file_with_every_figure() {
    let dir = std::env::temp_dir().join(format!("cl-report-{}", std::process::id()));
    let (code, out, err) = run(&[
        "report",
        "assets/scenarios/example1_disturbed.toml",
        "--out",
        dir.to_str().unwrap(),
        "--certify-secs",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["figures"], 5);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "no network"
    );
    assert!(!html.contains("<script"), "nothing to run");
    for section in [
        "The system",
        "Jacobians",
        "The conditions of Theorem 3",
        "CERTIFIED",
        "Simulated pairs",
        "Robustness margins",
        "inside the tube at every sample",
        "void controller(const double *x, double *u)",
    ] {
        assert!(html.contains(section), "the report has {section}");
    }
    // Every figure is a PNG that decodes to a non-blank image.
    for chunk in html.split("src=\"data:image/png;base64,").skip(1) {
        let b64 = &chunk[..chunk.find('"').unwrap()];
        let png = decode_base64(b64);
        let mut reader = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (900, 600));
        let first = &buf[..4];
        assert!(buf.chunks(4).any(|p| p != first), "a figure is blank");
    }
    let broken = temp_scenario("broken-report.toml", "states = [\"x1\"]\nf = [\"x1 +\"]\n");
    let (code, _, err) = run(&[
        "report",
        broken.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn robust_checks_the_disturbed_pair_and_proves_a_measurement_margin() {
    let (code, out, err) = run(&[
        "robust",
        "assets/scenarios/example1_disturbed.toml",
        "--max-boxes",
        "2000",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["disturbance"]["inside"], true);
    assert_eq!(v["disturbance"]["gain_bound"], 3.0);
    let eta = v["measurement_margin"]["eta_max"].as_f64().unwrap();
    // Example 1: c(η) = 2 − η, so rate 1 survives η up to 1 (and no more).
    assert!(eta > 0.8 && eta <= 1.0, "{eta}");
}

fn decode_base64(s: &str) -> Vec<u8> {
    let val = |c: u8| -> u32 {
        match c {
            b'A'..=b'Z' => (c - b'A') as u32,
            b'a'..=b'z' => (c - b'a' + 26) as u32,
            b'0'..=b'9' => (c - b'0' + 52) as u32,
            b'+' => 62,
            _ => 63,
        }
    };
    let bytes: Vec<u8> = s.bytes().filter(|c| *c != b'=').collect();
    let mut out = Vec::with_capacity(bytes.len() * 3 / 4);
    for chunk in bytes.chunks(4) {
        let mut v = 0u32;
        for (i, c) in chunk.iter().enumerate() {
            v |= val(*c) << (18 - 6 * i);
        }
        out.push((v >> 16) as u8);
        if chunk.len() > 2 {
            out.push((v >> 8) as u8);
        }
        if chunk.len() > 3 {
            out.push(v as u8);
        }
    }
    out
}

#[test]
fn the_three_state_scenario_has_a_report_too() {
    let dir = std::env::temp_dir().join(format!("cl-report3-{}", std::process::id()));
    let (code, out, err) = run(&[
        "report",
        "assets/scenarios/three_state.toml",
        "--out",
        dir.to_str().unwrap(),
        "--certify-secs",
        "2",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["figures"], 5);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.contains("pub fn controller(x: &amp;[f64; 3]) -&gt; [f64; 1]"));
}

#[test]
fn the_reactor_pairs_stay_under_the_bound_and_their_laws_certify() {
    for (path, n) in [
        ("assets/scenarios/cstr_consecutive.toml", 3),
        ("assets/scenarios/cstr_jacketed.toml", 4),
    ] {
        let (code, out, err) = run(&["simulate", path]);
        assert_eq!(code, 0, "{path}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let trajs = v["trajectories"].as_array().unwrap();
        assert_eq!(trajs.len(), 2, "{path}");
        for t in trajs {
            assert_eq!(t["termination"]["kind"], "completed", "{path}");
            assert_eq!(t["initial"].as_array().unwrap().len(), n);
        }
        // The hot start reaches Σ (crossing it, or sliding on it for a while): the cooling
        // switches off.
        assert!(
            !trajs[0]["events"].as_array().unwrap().is_empty(),
            "{path}: {}",
            trajs[0]["events"]
        );
        assert_eq!(v["distance"]["norm"], "2");
        assert!(
            v["bound"]["violated_at"].is_null(),
            "{path}: {}",
            v["bound"]
        );
        let (code, out, err) = run(&["certify", path]);
        assert_eq!(code, 0, "{path}: {out}{err}");
        assert!(out.contains("certified on"), "{out}");
        assert!(out.contains("forward invariant"), "{out}");
    }
}

#[test]
fn map_worst_over_hidden_says_where_a_hidden_state_breaks_condition_1() {
    // The consecutive-reaction reactor's law, and the same law at half strength, on the
    // (x1, x2) plane: the hidden temperature x3 decides.
    let sc = contraction_lab::core::model::shipped::shipped("cstr_consecutive");
    let law = sc.u_plus.clone().unwrap()[0].clone();
    let shipped = std::fs::read_to_string("assets/scenarios/cstr_consecutive.toml").unwrap();
    let weak = shipped.replace(&law, &format!("0.5*({law})"));
    assert_ne!(weak, shipped);
    let mut breaking = Vec::new();
    for (name, text) in [("full.toml", shipped), ("weak.toml", weak)] {
        let path = temp_scenario(name, &text);
        let out_file = path.with_extension("bin");
        let (code, out, err) = run(&[
            "map",
            path.to_str().unwrap(),
            "--grid",
            "40,30",
            "--loop",
            "plus",
            "--worst-over-hidden",
            "--out",
            out_file.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let w = &v["worst_over_hidden"];
        assert_eq!(w["states"], serde_json::json!(["x3"]));
        // The values are the library's projection, bit for bit.
        let sys = contraction_lab::core::model::system::System::new(
            &contraction_lab::core::model::scenario::Scenario::from_toml(&text).unwrap(),
        )
        .unwrap();
        let mut slice = contraction_lab::core::analysis::Slice::from_system(&sys);
        (slice.ax, slice.ay, slice.x, slice.y) =
            (0, 1, sys.scenario.range(0), sys.scenario.range(1));
        let p = contraction_lab::core::analysis::project(
            &sys,
            &slice,
            40,
            30,
            contraction_lab::jobs::projection::PROJECTION_STATES,
        );
        assert_eq!(w["per_axis"], p.hidden.per_axis);
        let bytes = std::fs::read(&out_file).unwrap();
        let vals: Vec<u64> = bytes
            .chunks(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        let lib: Vec<u64> = p.plus.values.iter().map(|v| v.to_bits()).collect();
        assert!(vals == lib, "{name}: the CLI's map is the library's");
        breaking.push(w["breaking"].as_u64().unwrap());
    }
    assert_eq!(breaking[0], 0, "the certified law breaks nothing");
    assert!(
        breaking[1] > 0,
        "the weaker law breaks condition 1 somewhere"
    );
}

#[test]
fn division_by_zero_is_a_located_error_with_exit_2() {
    let text = std::fs::read_to_string(EX1).unwrap();
    for (f, caret) in [
        ("-4*x1 + 1/0", "        ^^^"),
        ("1e308*x1^2 - 4*x1", "^^^^^^^^^^^^^^^^^"),
    ] {
        let p = temp_scenario(
            "div0.toml",
            &text.replace("f = [\"-4*x1\"", &format!("f = [\"{f}\"")),
        );
        let (code, out, err) = run(&["check", p.to_str().unwrap()]);
        assert_eq!(code, 2, "{f}: {out}{err}");
        assert!(err.contains("f[1]") && err.contains(caret), "{err}");
        assert!(!err.contains("Some("), "{err}");
    }
}
