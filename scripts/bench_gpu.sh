#!/usr/bin/env bash
# The GPU benchmark for a machine with a real GPU (NVIDIA or any Vulkan adapter), in well
# under 8 minutes: builds powder, runs the dam break (examples/dam_break.toml) at about 1 M
# and 4 M fluid particles on the GPU backend, and prints for each particle-steps/s, bytes of
# solver state per particle, and every pass's share of a step (GPU timestamp queries).
# Results go to stdout and, when OUT is set, to $OUT/bench_gpu.txt so they can be copied
# into docs/performance.md with the machine they came from.
#   scripts/bench_gpu.sh [N1 N2 ...]        (default: 1000000 4000000)
set -euo pipefail
cd "$(dirname "$0")/.."
[ $# -gt 0 ] && SIZES=("$@") || SIZES=(1000000 4000000)
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
report="${OUT:-$(mktemp -d)}/bench_gpu.txt"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
cargo build --release --locked --bin powder 2>&1 | tail -n 1
{
    echo "# powder GPU benchmark, $(date -u +%Y-%m-%dT%H:%MZ), commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
    echo "# host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
    command -v nvidia-smi >/dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | sed 's/^/# gpu: /'
    for n in "${SIZES[@]}"; do
        echo
        echo "## dam break, about $n fluid particles"
        # A few hundred steps: 2 ms of flow at 1 M particles; frames only at start and end.
        # stderr is not a terminal here, so no progress bar: the summary line, the solver
        # state's size and the per-pass table of 50 more steps.
        target/release/powder simulate examples/dam_break.toml -o "$work/run.mcap" --force --particles "$n" \
            --until 0.002 --frame-every 0.002 --backend gpu --profile 50 2>&1
        rm -f "$work/run.mcap"
    done
    echo
    echo "# total $(( $(date +%s) - start )) s including the build"
} | tee "$report"
echo "wrote $report" >&2
