#!/usr/bin/env bash
# Regenerates the README's picture: records one desk episode and has rerun's own viewer
# (rerun-sdk 0.36.3) take a screenshot of it, with software rendering on a virtual display.
#
#   pip install rerun-sdk==0.36.3
#   apt-get install xvfb xdotool mesa-vulkan-drivers
#   bash scripts/screenshot.sh [OUT.png [SCENE.toml]]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/desk.png}"
scene="${2:-scenes/desktop_assembly.toml}"
work="$(mktemp -d)"
trap '[ -n "${xvfb:-}" ] && kill "$xvfb" 2>/dev/null; rm -rf "$work"' EXIT

cargo run --release --quiet -- run "$scene" \
    --worker lazy --planner robust --seed 1 --record "$work/desk.rrd" > /dev/null

# A display nobody uses.
n=90
while [ -e "/tmp/.X11-unix/X$n" ] || [ -e "/tmp/.X$n-lock" ]; do n=$((n + 1)); done
display=":$n"
Xvfb "$display" -screen 0 1600x1000x24 > /dev/null 2>&1 &
xvfb=$!
sleep 1
# The viewer panics as it quits after a screenshot under Xvfb; the picture is written by then.
DISPLAY="$display" rerun "$work/desk.rrd" --window-size 1600x1000 --renderer vulkan \
    --screenshot-to "$work/shot.png" > "$work/rerun.log" 2>&1 &
viewer=$!
# The pointer off the views once the window is up (a hover draws a tooltip into the picture).
for _ in 1 2 3 4 5 6; do
    sleep 0.5
    DISPLAY="$display" xdotool mousemove 1599 999 2> /dev/null || true
done
wait "$viewer" || true
if [ ! -s "$work/shot.png" ]; then
    cat "$work/rerun.log" >&2
    echo "screenshot.sh: rerun wrote no screenshot" >&2
    exit 1
fi
mkdir -p "$(dirname "$out")"
# The viewer renders at twice the window's size; half of it reads as well and weighs a quarter
# (Pillow comes with rerun-sdk).
python3 -c 'import sys; from PIL import Image
im = Image.open(sys.argv[1]); im.resize((im.width // 2, im.height // 2), Image.LANCZOS).save(sys.argv[2], optimize=True)' \
    "$work/shot.png" "$out"
echo "wrote $out"
