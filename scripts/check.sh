#!/usr/bin/env bash
# Everything CI runs, in order: the fast checks first (fmt, the lint of the workflows and the
# spelling of the docs, clippy, rustdoc: they need only the toolchain and a few wheels from
# PyPI, so a slip fails in minutes, before any package is installed), then setup, clippy for
# wasm32, the binary, the tests (unit, kittest UI, headless render, CLI, layering, in one
# integration binary), the wasm build, the browser and desktop smoke tests, and the figures
# of every shipped scenario. Artifacts (screenshots, figures) land in artifacts/.
# The workflows in .github/workflows/ run commands of this file, verbatim (scripts/lint.sh
# checks it): change a command here and there together.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
step() { echo; echo "== $* ($(( $(date +%s) - start )) s)"; }

rustup component add rustfmt clippy >/dev/null 2>&1 || true

step "cargo fmt --check"
cargo fmt --all -- --check

step "lint: workflows (actionlint, shellcheck), their commands, spelling of README.md and docs/ (typos)"
bash scripts/lint.sh

step "cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets --quiet -- -D warnings

step "cargo doc --no-deps (warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet

step setup
bash scripts/setup.sh
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
chmod 700 "$XDG_RUNTIME_DIR"
mkdir -p artifacts

step "cargo clippy --target wasm32-unknown-unknown -- -D warnings"
cargo clippy --target wasm32-unknown-unknown --lib --bins --quiet -- -D warnings

step "cargo build (the binary the smoke tests and the figures run)"
cargo build --bin contraction-lab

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
