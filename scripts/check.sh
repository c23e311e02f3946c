#!/usr/bin/env bash
# Everything CI runs, in order: the fast checks first (fmt, clippy, docs: they need only
# the toolchain, so a style slip fails in minutes, before any package is installed), then
# setup, clippy for wasm32, the tests (unit, kittest UI, headless render, CLI, layering, in
# one integration binary), the wasm build, the browser and desktop smoke tests, and the
# figures of every shipped scenario. Artifacts (screenshots, figures) land in artifacts/.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
step() { echo; echo "== $* ($(( $(date +%s) - start )) s)"; }

rustup component add rustfmt clippy >/dev/null 2>&1 || true

step "cargo fmt --check"
cargo fmt --all -- --check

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
