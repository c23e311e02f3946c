#!/usr/bin/env bash
# Builds the browser demo into dist/ (index.html + wasm + js). Needs the wasm32 target and
# wasm-bindgen-cli at the version in Cargo.lock (scripts/setup.sh installs both).
set -euo pipefail
cd "$(dirname "$0")/.."
profile=${PROFILE:-wasm-release}
cargo build --profile "$profile" --target wasm32-unknown-unknown --bin contraction-lab
dir=$profile; [ "$profile" = dev ] && dir=debug
rm -rf dist && mkdir -p dist
wasm-bindgen --target web --no-typescript --out-dir dist --out-name contraction-lab \
  "target/wasm32-unknown-unknown/$dir/contraction-lab.wasm"
cp web/index.html web/worker.js dist/
ls -l dist
echo "wasm size: $(stat -c %s dist/contraction-lab_bg.wasm) bytes"
