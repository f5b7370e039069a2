#!/usr/bin/env bash
# Regenerates the pictures of the bundled example scenes under docs/img/ with
# `powder render`: each scene is simulated at a small size on the CPU reference (quick, and
# the same on every machine), then drawn on the GPU path (Mesa lavapipe by default).
#
#   bash scripts/render_examples.sh [OUT_DIR]     (default docs/img)
#
# Same binary, same adapter: the same image bytes, so `git diff --stat docs/img` after a
# rerun shows only pictures whose run or drawing really changed.
set -euo pipefail
cd "$(dirname "$0")/.."

export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
export SOURCE_DATE_EPOCH="${SOURCE_DATE_EPOCH:-1700000000}"

out="${1:-docs/img}"
work="target/render_examples"
mkdir -p "$out" "$work"
cargo build --release --quiet
powder="$PWD/target/release/powder"
size="640x360"

# Dam break (Martin & Moyce): about 3000 fluid particles, 0.3 s, a frame every 0.05 s.
"$powder" simulate examples/dam_break.toml -o "$work/dam_break.mcap" --force --backend cpu \
    --particles 3000 --until 0.3 --frame-every 0.05 --quiet
"$powder" render "$work/dam_break.mcap" --at 0.3 --view side --size "$size" -o "$out/dam_break_side.png" --force
"$powder" render "$work/dam_break.mcap" --at 0.3 --size "$size" -o "$out/dam_break_oblique.png" --force
"$powder" render "$work/dam_break.mcap" --from 0 --to 0.3 --fps 20 --size 480x270 --range 0:1.6 \
    -o "$out/dam_break.gif" --force

# Block sliding down the 30-degree plane: the scene's own resolution, 0.1 s.
"$powder" simulate examples/inclined_slide.toml -o "$work/inclined_slide.mcap" --force --backend cpu \
    --until 0.1 --frame-every 0.05 --quiet
"$powder" render "$work/inclined_slide.mcap" --at 0.1 --view side --size "$size" -o "$out/inclined_slide.png" --force

ls -l "$out"
