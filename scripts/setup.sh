#!/usr/bin/env bash
# Installs what the checks need on a fresh machine that has only the Rust toolchain:
# Debian packages (lavapipe, Xvfb, Chromium, ImageMagick), the wasm32 target,
# wasm-bindgen-cli at the Cargo.lock version, and playwright-core for the browser test.
set -euo pipefail
cd "$(dirname "$0")/.."

pkgs=(mesa-vulkan-drivers libvulkan1 libegl1 libgl1 xvfb xauth imagemagick chromium
      libxkbcommon-x11-0 libx11-xcb1 libxcursor1 libxrandr2 libxi6 xdotool)
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
# Commands that may come from outside Debian's packages on this machine.
command -v python3 >/dev/null || missing+=(python3)
command -v node >/dev/null || missing+=(nodejs)
command -v npm >/dev/null || missing+=(npm)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "setup: missing Debian packages: ${missing[*]}" >&2
    echo "setup: install them with: sudo apt-get install ${missing[*]}" >&2
    exit 1
  fi
fi

rustup component add rustfmt clippy >/dev/null 2>&1 || true
rustup target list --installed | grep -q wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown

want=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"/\1/p')
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [ "$have" != "$want" ]; then
  echo "setup: installing wasm-bindgen-cli $want (have: ${have:-none})"
  cargo install wasm-bindgen-cli --version "$want" --quiet
fi

if [ ! -d scripts/browser/node_modules/playwright-core ]; then
  (cd scripts/browser && npm install --no-audit --no-fund --silent)
fi
echo "setup: ok"
