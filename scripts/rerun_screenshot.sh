#!/usr/bin/env bash
# The README's picture of a replayed run in the Rerun viewer (docs/img/rerun_replay.png):
# the dam break at 3600 particles to t = 0.3 s, streamed with `powder replay --connect` into
# the real viewer from PyPI rerun-sdk (same version as the crate), headless on lavapipe (no
# X server needed), which then saves a screenshot (scripts/rerun_screenshot.py). The viewer
# shows the recording at its last time. A few minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" docs/img && chmod 700 "$XDG_RUNTIME_DIR"
[ -x target/release/powder ] || cargo build --release --locked
command -v rerun >/dev/null || { echo "rerun_screenshot: needs the rerun viewer: pip install rerun-sdk==0.36.3" >&2; exit 2; }
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
target/release/powder simulate examples/dam_break.toml -o "$out/dam.mcap" --force --particles 3600 --until 0.3 --quiet
python3 scripts/rerun_screenshot.py "$out/dam.mcap" docs/img/rerun_replay.png --range 0:2
