#!/usr/bin/env bash
# Desktop smoke test: starts the real app (eframe + wgpu) under Xvfb, screenshots the
# screen and fails when it is blank or uniform.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/debug/contraction-lab}
out=${2:-artifacts}
mkdir -p "$out"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
chmod 700 "$XDG_RUNTIME_DIR"
home=$(mktemp -d)  # fresh persistence, so the default scenario shows
shot="$out/desktop.png"
rm -f "$shot"
HOME=$home xvfb-run -a -s "-screen 0 1400x900x24" bash -c "
  '$bin' > '$out/desktop.log' 2>&1 &
  pid=\$!
  for i in \$(seq 1 40); do sleep 1; kill -0 \$pid 2>/dev/null || break; [ \$i -ge ${SMOKE_WAIT:-12} ] && break; done
  import -window root '$shot'
  kill \$pid 2>/dev/null || true
"
[ -s "$shot" ] || { echo "desktop smoke test FAILED: no screenshot"; cat "$out/desktop.log"; exit 1; }
sd=$(convert "$shot" -colorspace Gray -format "%[fx:standard_deviation]" info:)
colours=$(identify -format "%k" "$shot")
echo "desktop window: luminance sd $sd, $colours colours ($shot)"
awk -v sd="$sd" -v k="$colours" 'BEGIN { exit !(sd > 0.04 && k > 50) }' || {
  echo "desktop smoke test FAILED: the screenshot is blank or uniform"; cat "$out/desktop.log"; exit 1; }
echo "desktop smoke test passed"
