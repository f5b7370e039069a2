#!/usr/bin/env bash
# What the snow/air mixture costs (issue 3), measured in one run on this machine:
#  1. cost per step of each switchable term relative to single phase: the same 3-D box of
#     particles (a 10 cm release in still air, 8000 particles at dx = 1 cm), every pass
#     timed over N steps with `powder simulate --profile N` (GPU timestamp queries; the
#     wall clock on the CPU);
#  2. the time-step penalty of the density ratio: the common Tait stiffness gives the light
#     phase the sound speed c0 sqrt(rho+/rho-), and the CFL step falls with it; with
#     numerics.stiffness = "per-phase" every phase has c0.
# Usage: scripts/bench_mixture.sh [gpu|cpu] [N]. Prints markdown tables; asserts nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
BACKEND="${1:-gpu}"
N="${2:-20}"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
[ -x target/release/powder ] || cargo build --release --locked
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

# scene MODEL [ratio] [box release]: MODEL is single (one phase filling the box) or the
# mixture terms on; box and release are the x y z extents as TOML arrays.
scene() {
    local model="$1" ratio="${2:-100}" box="${3:-[0.4, 0.2, 0.1]}" release="${4:-[0.1, 0.1, 0.1]}"
    cat <<TOML
[domain]
min = [0.0, 0.0, 0.0]
max = $box
[gravity]
vector = [0.0, -9.81, 0.0]
[resolution]
spacing = 0.01
[numerics]
sound_speed = 15.0
[output]
end_time = 0.001
frame_every = 0.001
TOML
    if [ "$model" = single ]; then
        printf '[material]\ndensity = 100.0\nviscosity = 1e-3\n[[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = %s\n' "$box"
    else
        local mixing=false coupling=false loglap=false
        case "$model" in
            *mixing*) mixing=true ;;&
            *coupling*) coupling=true ;;&
            *log*) loglap=true ;;
        esac
        printf '[mixture]\nsnow_density = %s\nsnow_viscosity = 1e-3\nair_density = 1.0\nair_viscosity = 1.5e-5\n' "$ratio"
        printf 'mixing = %s\ncoupling = %s\nlog_laplacian = %s\nambient_air = true\n' "$mixing" "$coupling" "$loglap"
        printf '[[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = %s\nphi = 1.0\n' "$release"
    fi
}

total_ms() { awk '$1 == "total" { print $2 }'; }

echo "Cost per step on backend $BACKEND ($N profiled steps, 8000 particles):"
echo
echo "| model | ms/step | relative to single phase |"
echo "|---|---|---|"
base=""
for model in single "mixture, no terms" "mixture + mixing" "mixture + coupling" "mixture + log" "mixture + mixing + coupling + log"; do
    scene "$model" > "$out/s.toml"
    ms="$(target/release/powder simulate "$out/s.toml" -o "$out/s.mcap" --force --backend "$BACKEND" --quiet --profile "$N" | total_ms)"
    [ -z "$base" ] && base="$ms"
    echo "| $model | $ms | $(awk -v a="$ms" -v b="$base" 'BEGIN { printf "%.2f", a / b }') |"
done
echo
echo "Time step against the density ratio (all terms on; common stiffness: CFL at the light phase's sound speed; per phase: at c0):"
echo
echo "| rho+/rho- | common: dt [s] | steps per simulated second | dt penalty | per-phase: dt [s] | steps per simulated second | dt penalty |"
echo "|---|---|---|---|---|---|---|"
# final_dt LOG: the last step's dt.
final_dt() {
    target/release/powder inspect "$1" --json | python3 -c 'import json,sys; print("%.4g" % json.load(sys.stdin)["diagnostics"]["final"]["dt"])'
}
dt1=""
for ratio in 1 10 100 1000; do
    # A 10 cm box (dt does not depend on its size) run for 0.02 s, so the equal steps the
    # sample grid imposes are within 0.5 % of the stability limit. Equal viscosities keep
    # nu_bar defined at a ratio of 1.
    scene "mixture + mixing + coupling + log" "$ratio" "[0.1, 0.1, 0.1]" "[0.05, 0.05, 0.05]" \
        | sed -e 's/^air_viscosity = 1.5e-5$/air_viscosity = 1e-3/' -e 's/^end_time = 0.001$/end_time = 0.02/' -e 's/^frame_every = 0.001$/frame_every = 0.02\ndiagnostics_every = 0.02/' > "$out/r.toml"
    target/release/powder simulate "$out/r.toml" -o "$out/r.mcap" --force --backend cpu --quiet
    dt="$(final_dt "$out/r.mcap")"
    sed -e 's/^sound_speed = 15.0$/sound_speed = 15.0\nstiffness = "per-phase"/' "$out/r.toml" > "$out/p.toml"
    target/release/powder simulate "$out/p.toml" -o "$out/p.mcap" --force --backend cpu --quiet
    dtp="$(final_dt "$out/p.mcap")"
    [ -z "$dt1" ] && dt1="$dt"
    row() { echo "$1 | $(awk -v d="$1" 'BEGIN { printf "%.0f", 1 / d }') | $(awk -v a="$dt1" -v b="$1" 'BEGIN { printf "%.1f", a / b }')"; }
    echo "| $ratio | $(row "$dt") | $(row "$dtp") |"
done
echo
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
