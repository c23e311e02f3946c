#!/usr/bin/env bash
# Desktop smoke test: starts the real app (eframe + wgpu) under Xvfb, screenshots the
# screen and fails when it is blank or uniform; then presses Ctrl+E and Ctrl+Shift+E (export
# the current view as a PNG and an SVG figure named after the scenario; with
# CONTRACTION_LAB_SAVE_DIR set they go there instead of through a save dialog, for which
# Xvfb has no desktop portal) and checks both files, and Alt+C (certify) redraws the window.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=$(realpath "${1:-target/debug/contraction-lab}")
out=$(realpath -m "${2:-artifacts}")
mkdir -p "$out"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
chmod 700 "$XDG_RUNTIME_DIR"
home=$(mktemp -d)  # fresh persistence, so the default scenario shows
work=$(mktemp -d)  # where exports land (CONTRACTION_LAB_SAVE_DIR)
shot="$out/desktop.png"
rm -f "$shot"
(cd "$work" && HOME=$home CONTRACTION_LAB_SAVE_DIR=$work xvfb-run -a -s "-screen 0 1400x900x24" bash -c "
  '$bin' > '$out/desktop.log' 2>&1 &
  pid=\$!
  for i in \$(seq 1 40); do sleep 1; kill -0 \$pid 2>/dev/null || break; [ \$i -ge ${SMOKE_WAIT:-12} ] && break; done
  import -window root '$shot'
  w=\$(xdotool search --name contraction-lab | head -1)
  xdotool windowfocus --sync \$w
  xdotool key --window \$w ctrl+e
  sleep 3
  xdotool key --window \$w ctrl+shift+e
  sleep 3
  xdotool key --window \$w alt+c
  sleep 4
  import -window root '$out/desktop-certified.png'
  kill \$pid 2>/dev/null || true
")
[ -s "$shot" ] || { echo "desktop smoke test FAILED: no screenshot"; cat "$out/desktop.log"; exit 1; }
sd=$(convert "$shot" -colorspace Gray -format "%[fx:standard_deviation]" info:)
colours=$(identify -format "%k" "$shot")
echo "desktop window: luminance sd $sd, $colours colours ($shot)"
awk -v sd="$sd" -v k="$colours" 'BEGIN { exit !(sd > 0.04 && k > 50) }' || {
  echo "desktop smoke test FAILED: the screenshot is blank or uniform"; cat "$out/desktop.log"; exit 1; }
stem="$work/example_1_di_bernardo_fiore-heatmap"
[ -s "$stem.png" ] || { echo "desktop smoke test FAILED: Ctrl+E did not export the view"; ls "$work"; cat "$out/desktop.log"; exit 1; }
cp "$stem.png" "$out/desktop-export-heatmap.png"
echo "Ctrl+E exported $(identify -format '%wx%h' "$stem.png") px of the heatmap figure"
grep -q "<svg" "$stem.svg" 2>/dev/null || { echo "desktop smoke test FAILED: Ctrl+Shift+E did not export an SVG"; ls "$work"; exit 1; }
cp "$stem.svg" "$out/desktop-export-heatmap.svg"
echo "Ctrl+Shift+E exported an SVG of $(wc -c < "$stem.svg") bytes"
# Alt+C certifies the conditions on C_d: the boxes and the verdict change the window.
changed=$(compare -metric AE -fuzz 10% "$shot" "$out/desktop-certified.png" null: 2>&1 || true)
echo "Alt+C (certify): ${changed%% *} pixels changed"
awk -v c="${changed%% *}" 'BEGIN { exit !(c > 2000) }' || {
  echo "desktop smoke test FAILED: Alt+C did not change the window"; exit 1; }
# Without a file dialog (no session D-Bus for the XDG portal, no zenity; SAVE_DIR unset):
# Ctrl+S and Ctrl+E save into the working directory and say so, instead of "the dialog was
# closed" for a dialog that never appeared.
nodialog=$(mktemp -d)
(cd "$nodialog" && env -u DBUS_SESSION_BUS_ADDRESS -u CONTRACTION_LAB_SAVE_DIR HOME=$home \
  XDG_RUNTIME_DIR="$(mktemp -d)" xvfb-run -a -s "-screen 0 1400x900x24" bash -c "
  '$bin' > '$out/desktop-nodialog.log' 2>&1 &
  pid=\$!
  for i in \$(seq 1 40); do sleep 1; kill -0 \$pid 2>/dev/null || break; [ \$i -ge ${SMOKE_WAIT:-12} ] && break; done
  w=\$(xdotool search --name contraction-lab | head -1)
  xdotool windowfocus --sync \$w
  xdotool key --window \$w ctrl+s
  sleep 2
  xdotool key --window \$w ctrl+e
  sleep 3
  import -window root '$out/desktop-nodialog.png'
  kill \$pid 2>/dev/null || true
")
for f in example_1_di_bernardo_fiore.toml example_1_di_bernardo_fiore-heatmap.png; do
  [ -s "$nodialog/$f" ] || { echo "desktop smoke test FAILED: without a file dialog, $f was not saved in the working directory"; ls "$nodialog"; cat "$out/desktop-nodialog.log"; exit 1; }
done
grep -q '^states' "$nodialog/example_1_di_bernardo_fiore.toml" || { echo "desktop smoke test FAILED: the saved scenario is not TOML"; exit 1; }
echo "without a file dialog: Ctrl+S and Ctrl+E saved into the working directory"
echo "desktop smoke test passed"
