#!/usr/bin/env bash
# The README's pictures of the seed thesis's four scenes (docs/img/thesis_fig50N-*.png):
# each scene at 4096 particles to t = 0.15 s in both formulations (CPU), rendered at
# 480x270 with phi on a fixed 0-1 scale. About 10 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" docs/img && chmod 700 "$XDG_RUNTIME_DIR"
[ -x target/release/powder ] || cargo build --release --locked
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for f in 501 502 503 504; do
    for form in powder thesis; do
        target/release/powder simulate "examples/thesis_fig$f.toml" -o "$out/$f-$form.mcap" --force \
            --formulation "$form" --backend cpu --particles 4096 --until 0.15 --quiet
        target/release/powder render "$out/$f-$form.mcap" --at 0.15 -o "docs/img/thesis_fig$f-$form.png" --force \
            --color phi --range 0:1 --size 480x270
    done
done
