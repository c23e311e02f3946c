//! The pure math core must not depend on the UI or GPU stacks, and its folders import only
//! the layers below them; the jobs layer imports the core only; the ui layer must not
//! touch wgpu, the renderer or the CLI, and the jobs never import the ui; only main.rs and
//! host/ know the target. This test reads the sources and fails on a forbidden import.

use std::path::Path;

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

fn offenders(dir: &str, forbidden: &[&str]) -> Vec<String> {
    let mut files = Vec::new();
    rust_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join(dir), &mut files);
    assert!(!files.is_empty(), "no sources under {dir}");
    let mut bad = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for name in forbidden {
                if code.contains(&format!("{name}::")) || code.contains(&format!("use {name}")) {
                    bad.push(format!("{}:{}: {}", f.display(), i + 1, line.trim()));
                }
            }
        }
    }
    bad
}

#[test]
fn core_imports_no_ui_or_gpu_crate() {
    let bad = offenders(
        "src/core",
        &[
            "egui",
            "eframe",
            "egui_plot",
            "egui_wgpu",
            "wgpu",
            "clap",
            "anyhow",
            "crate::jobs",
            "crate::ui",
            "crate::render",
            "crate::cli",
        ],
    );
    assert!(
        bad.is_empty(),
        "the math core must stay pure:\n{}",
        bad.join("\n")
    );
}

/// The core's folders are layers, bottom up: expr → model → (analysis | sim) → verify →
/// design. Each may import only the layers before it (analysis and sim side by side).
#[test]
fn core_folders_import_only_lower_layers() {
    let layers: [(&str, &[&str]); 5] = [
        ("expr", &["model", "analysis", "sim", "verify", "design"]),
        ("model", &["analysis", "sim", "verify", "design"]),
        ("analysis", &["sim", "verify", "design"]),
        ("sim", &["analysis", "verify", "design"]),
        ("verify", &["analysis", "sim", "design"]),
    ];
    let mut bad = Vec::new();
    for (layer, above) in layers {
        let forbidden: Vec<String> = above.iter().map(|m| format!("crate::core::{m}")).collect();
        let forbidden: Vec<&str> = forbidden.iter().map(String::as_str).collect();
        bad.extend(offenders(&format!("src/core/{layer}"), &forbidden));
    }
    assert!(
        bad.is_empty(),
        "a core layer imports one above it:\n{}",
        bad.join("\n")
    );
}

#[test]
fn ui_does_not_touch_wgpu_the_renderer_or_the_cli() {
    let bad = offenders(
        "src/ui",
        &["wgpu", "egui_wgpu", "crate::cli", "crate::render"],
    );
    assert!(
        bad.is_empty(),
        "the ui layer goes through egui only:\n{}",
        bad.join("\n")
    );
}

#[test]
fn jobs_import_the_core_only() {
    let bad = offenders(
        "src/jobs",
        &[
            "egui",
            "eframe",
            "egui_plot",
            "egui_wgpu",
            "wgpu",
            "crate::ui",
            "crate::render",
            "crate::cli",
        ],
    );
    assert!(
        bad.is_empty(),
        "the jobs layer stands on the core alone:\n{}",
        bad.join("\n")
    );
}

#[test]
fn ui_imports_jobs_and_jobs_never_import_ui() {
    let mut files = Vec::new();
    rust_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("src/ui"),
        &mut files,
    );
    let uses_jobs = files.iter().any(|f| {
        std::fs::read_to_string(f)
            .unwrap()
            .contains("crate::jobs::")
    });
    assert!(
        uses_jobs,
        "the ui starts its background work through crate::jobs"
    );
    let bad = offenders("src/jobs", &["crate::ui"]);
    assert!(
        bad.is_empty(),
        "the jobs layer must not import the ui:\n{}",
        bad.join("\n")
    );
}

#[test]
fn only_main_and_host_know_the_target() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    for f in files {
        if f == root.join("main.rs") || f.starts_with(root.join("host")) {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(
            !text.contains("target_arch"),
            "{} mentions target_arch; only main.rs and host/ may",
            f.display()
        );
    }
}

/// `verify::error` sits under every proof on boxes: it imports no other file of `verify`,
/// and no file of the core reaches `CertifyError` through `certify` (which would make the
/// certificate a dependency of the guard, invariance or robustness just for its error).
#[test]
fn certify_error_lives_below_the_proofs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let error = std::fs::read_to_string(root.join("src/core/verify/error.rs")).unwrap();
    for line in error.lines() {
        let code = line.split("//").next().unwrap_or("");
        assert!(
            !(code.contains("super::") || code.contains("crate::core::verify")),
            "verify/error.rs imports another verify file: {}",
            line.trim()
        );
    }
    let mut files = Vec::new();
    rust_files(&root.join("src/core"), &mut files);
    let mut bad = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        // A `use` may span lines: judge each statement whole.
        for stmt in text.split(';') {
            let code: String = stmt
                .lines()
                .map(|l| l.split("//").next().unwrap_or(""))
                .collect();
            if code.contains("certify::") && code.contains("CertifyError") {
                bad.push(format!("{}: {}", f.display(), code.trim()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "CertifyError is imported from verify::error, not through certify:\n{}",
        bad.join("\n")
    );
}

/// Every folder of the core opens its `mod.rs` with a `//!` doc saying what lives there.
#[test]
fn core_folders_say_what_lives_there() {
    folders_say_what_lives_there("src/core");
}

/// Every `mod.rs` under `dir` opens with a `//!` doc.
fn folders_say_what_lives_there(dir: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    for f in files.iter().filter(|f| f.ends_with("mod.rs")) {
        let text = std::fs::read_to_string(f).unwrap();
        assert!(
            text.starts_with("//!"),
            "{} does not open with a `//!` doc",
            f.display()
        );
    }
}

/// Every folder of the ui opens its `mod.rs` with a `//!` doc too, and the views read the
/// model's types (through `crate::ui`) but import none of the playground's files: the
/// playground imports the views, never the other way round.
#[test]
fn ui_folders_say_what_lives_there_and_views_stay_below_the_playground() {
    folders_say_what_lives_there("src/ui");
    let bad = offenders(
        "src/ui/views",
        &["crate::ui::playground", "super::playground"],
    );
    assert!(
        bad.is_empty(),
        "a view imports the playground:\n{}",
        bad.join("\n")
    );
}
