#!/usr/bin/env bash
# Particle-steps per second of the dam break at about N fluid particles (default 30000) on
# both backends, measured in one run on this machine. Usage:
#   scripts/bench_dam_break.sh [N] [SIM_SECONDS]
# Prints one markdown table row per backend. Timings are the simulate command's own
# summary (solver + log writing, excluding start-up), not asserted anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-30000}"
UNTIL="${2:-0.005}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
[ -x target/release/powder ] || cargo build --release --locked
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
echo "| backend | adapter | fluid particles | steps | wall s | particle-steps/s |"
echo "|---|---|---|---|---|---|"
for backend in gpu cpu; do
    line="$(target/release/powder simulate examples/dam_break.toml -o "$out/$backend.mcap" --force \
        --particles "$N" --until "$UNTIL" --frame-every "$UNTIL" --backend "$backend" 2>&1 | tail -n 1)"
    # powder: F fluid + W wall particles, S steps to t = T s in X s (R particle-steps/s, ADAPTER), ...
    echo "$line" | sed -E 's/^powder: ([0-9]+) fluid .* ([0-9]+) steps to t = [0-9.]+ s in ([0-9.]+) s \(([0-9.e+-]+) particle-steps\/s, (.*)\), [0-9]+ frames.*$/| '"$backend"' | \5 | \1 | \2 | \3 | \4 |/'
done
echo
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
