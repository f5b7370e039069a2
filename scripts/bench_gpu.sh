#!/usr/bin/env bash
# The one-shot GPU benchmark (issue 19) for a machine with a real GPU (NVIDIA or any Vulkan
# adapter), in under 8 minutes wall. It gets one run there and no rehearsal, so every step
# is rehearsed here on lavapipe at small sizes (`--quick`).
#
#   1. build powder and the test binary (release);
#   2. the GPU-against-CPU and golden tests on this adapter (`cargo test gpu_vs_cpu:: check::`);
#   3. every golden of tests/golden/scenes.txt run on this adapter's GPU backend and checked:
#      each scene's worst curve in band units (1 = the band's edge), i.e. how much of a band
#      made on lavapipe another adapter uses;
#   4. the dam break (examples/dam_break.toml, one phase) and the powder cloud
#      (examples/powder_cloud.toml, the mixture) at 1 M, 4 M and 16 M fluid particles, a few
#      hundred steps each: particle-steps/s, solver bytes per particle, each pass's share of
#      a step (GPU timestamps);
#   4b. the 2-D dam break with the incompressible solve (dfsph) at the first size: steps,
#      wall time, the solves' iterations per step;
#   5. the largest dam break the adapter takes: from 256 M down, the first size not refused
#      (a refusal names the buffer and the limit that refuse it).
#
# Each run stops when the time budget (BENCH_BUDGET seconds, default 450, build included)
# would be overrun, and says what it skipped. Results go to stdout and to
# $OUT/bench_gpu.txt (OUT unset: a temporary folder), for docs/performance.md with the
# card and the date.
#   scripts/bench_gpu.sh [--quick] [N1 N2 ...]   (default sizes 1000000 4000000 16000000;
#                                                 --quick: 40000 80000, for lavapipe)
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
if [ "${1:-}" = "--quick" ]; then quick=1; shift; fi
if [ $# -gt 0 ]; then SIZES=("$@"); elif [ $quick = 1 ]; then SIZES=(40000 80000); else SIZES=(1000000 4000000 16000000); fi
BUDGET="${BENCH_BUDGET:-450}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
out_dir="${OUT:-$(mktemp -d)}"
report="$out_dir/bench_gpu.txt"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
start=$(date +%s)
powder=target/release/powder

# Seconds of the budget left.
left() { echo $(( BUDGET - ($(date +%s) - start) )); }
# Runs "$@" under a timeout of at most the budget left, or says it is skipped when less
# than $1 seconds are left.
budgeted() {
    local need=$1; shift
    local l; l=$(left)
    if [ "$l" -lt "$need" ]; then echo "skipped (time budget: ${l} s left, this needs about ${need} s): $*"; return 0; fi
    timeout "$l" "$@" || echo "exit $? (timeout or failure): $*"
}
# The worst curve of a `powder check --json` report: result, name and band units.
worst_curve() {
    python3 -c '
import json, sys
r = json.load(sys.stdin)
c = max(r["curves"], key=lambda c: c["worst"]["band_units"] if c.get("worst") else -1)
print("{}: worst {} at {:.3f} of its band".format(r["result"], c["name"], c["worst"]["band_units"]))
' 2>/dev/null || echo "(no report)"
}

{
    echo "# powder GPU benchmark, $(date -u +%Y-%m-%dT%H:%MZ), commit $(git rev-parse --short HEAD 2>/dev/null || echo unknown)"
    echo "# host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
    if command -v nvidia-smi >/dev/null; then
        nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | sed 's/^/# gpu: /'
    fi

    echo
    echo "## 1. build"
    cargo build --release --locked --bin powder 2>&1 | tail -n 1
    budgeted 60 cargo test --release --locked --no-run 2>&1 | tail -n 1
    echo "build done at $(( $(date +%s) - start )) s"

    echo
    echo "## 2. GPU-against-CPU and golden tests on this adapter"
    budgeted 90 cargo test --release --locked -- gpu_vs_cpu:: check:: 2>&1 | grep -E "^test |test result" | grep -v " ignored" || true

    echo
    echo "## 3. the goldens (tests/golden/scenes.txt) on this adapter"
    grep -v '^#' tests/golden/scenes.txt | grep -v '^[[:space:]]*$' | while read -r name scene rest; do
        opts="${rest%%|*}"
        # shellcheck disable=SC2086
        if budgeted 20 "$powder" simulate "$scene" -o "$work/$name.mcap" --force $opts --backend gpu --quiet 2>&1; then
            if [ -f "$work/$name.mcap" ]; then
                printf '%-16s ' "$name"
                "$powder" check "$work/$name.mcap" --golden "tests/golden/$name.json" --json 2>/dev/null | worst_curve
            fi
        fi
        rm -f "$work/$name.mcap"
    done

    echo
    echo "## 4. speed and memory"
    for scene in dam_break powder_cloud; do
        for n in "${SIZES[@]}"; do
            echo
            echo "### $scene, about $n fluid particles"
            # A few hundred steps (2 ms of the dam break, 1 ms of the cloud at 1 M); frames only
            # at the start and the end. stderr is not a terminal here, so no progress bar: the
            # summary line, the solver state's size and the per-pass table of 50 more steps.
            until_s=0.002; [ $scene = powder_cloud ] && until_s=0.001
            budgeted 30 "$powder" simulate "examples/$scene.toml" -o "$work/run.mcap" --force --particles "$n" \
                --until "$until_s" --frame-every "$until_s" --backend gpu --profile 50 2>&1
            rm -f "$work/run.mcap"
        done
    done

    echo
    echo "## 4b. the incompressible solve (numerics.formulation = \"dfsph\")"
    # The 2-D dam break with the divergence-free solve at the first size, to 0.03 s (T =
    # 0.56, the column slumping): its steps, wall time and the solves' iterations per step
    # (the summary lines); its particle-steps/s against the weakly compressible ones of 4.
    echo
    # (--quick: 5000 particles, 17 s on lavapipe, where 40 000 take over 200 s.)
    dfsph_n="${SIZES[0]}"; [ $quick = 1 ] && dfsph_n=5000
    echo "### dam_break_2d_dfsph, about $dfsph_n fluid particles, to 0.03 s"
    budgeted 60 "$powder" simulate examples/dam_break_2d_dfsph.toml -o "$work/run.mcap" --force --particles "$dfsph_n" \
        --until 0.03 --frame-every 0.03 --backend gpu 2>&1
    rm -f "$work/run.mcap"

    echo
    echo "## 5. the largest dam break this adapter takes"
    # A scene whose buffers exceed the adapter's limits is refused before any particle is
    # placed, with a line that names the buffer and the limit. From the largest size down,
    # the first one not refused within 20 s fits (it is stopped once it has started).
    for n in 256000000 128000000 64000000 32000000; do
        [ "$(left)" -lt 25 ] && { echo "skipped (time budget): the rest of the sizes"; break; }
        printf '%s particles: ' "$n"
        set +e
        timeout 20 "$powder" simulate examples/dam_break.toml -o "$work/big.mcap" --force --particles "$n" \
            --until 0.000001 --backend gpu --quiet > "$work/big.txt" 2>&1
        code=$?
        set -e
        rm -f "$work/big.mcap"
        case $code in
            0) echo "fits (ran)"; break ;;
            124) echo "fits (started; stopped after 20 s)"; break ;;
            *) tail -n 1 "$work/big.txt" | cut -c1-400 ;;
        esac
    done
    echo
    echo "# total $(( $(date +%s) - start )) s including the build (budget $BUDGET s)"
} 2>&1 | tee "$report"
echo "wrote $report" >&2
