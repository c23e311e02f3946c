#!/usr/bin/env bash
# Everything CI runs, in order: setup, fmt, clippy, tests (unit, kittest UI, headless
# render, CLI, layering), the wasm build, the browser and desktop smoke tests, and the
# figures of every shipped scenario. Artifacts (screenshots, figures) land in artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
step() { echo; echo "== $* ($(( $(date +%s) - start )) s)"; }

step setup
bash scripts/setup.sh
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
chmod 700 "$XDG_RUNTIME_DIR"
mkdir -p artifacts

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets --quiet -- -D warnings

step "cargo test"
cargo test

step "wasm32 build"
bash scripts/build-web.sh | tee artifacts/wasm-size.txt

step "design report of the disturbed Example 1 (the browser test opens it offline)"
target/debug/contraction-lab report assets/scenarios/example1_disturbed.toml --out artifacts/report

step "browser smoke test (headless Chromium)"
(cd scripts/browser && node smoke.mjs ../../dist ../../artifacts)

step "desktop smoke test (Xvfb)"
bash scripts/desktop-smoke.sh target/debug/contraction-lab artifacts

step "figures of every shipped scenario (debug build, lavapipe)"
target/debug/contraction-lab figures --scenarios assets/scenarios --out artifacts/figures

step "all checks passed"
echo "check.sh wall time: $(( $(date +%s) - start )) s"
