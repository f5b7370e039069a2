#!/usr/bin/env bash
# Runs every bundled example at CI size on both backends with two powder binaries and
# compares the logs record by record (scripts/compare_logs.py): the check that a refactor
# leaves what powder computes and writes unchanged.
#
#   bash scripts/compare_examples.sh BEFORE_BIN AFTER_BIN [WORKDIR]
#
# The thesis scenes run on the CPU only (their formulation is CPU-only). Exit 1 if any
# pair of logs differs or a run fails on one side only.
set -uo pipefail
cd "$(dirname "$0")/.."
repo="$PWD"
abs() { case "$1" in /*) echo "$1" ;; *) echo "$repo/$1" ;; esac; }
before="$(abs "$1")"; after="$(abs "$2")"; work="$(abs "${3:-target/compare_examples}")"
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
export SOURCE_DATE_EPOCH=0
mkdir -p "$XDG_RUNTIME_DIR" "$work/before" "$work/after" && chmod 700 "$XDG_RUNTIME_DIR"

# NAME SCENE BACKENDS OPTIONS: the goldens' sizes (tests/golden/scenes.txt) and, for the
# other examples, a few steps at a few thousand particles.
cases=(
  "dam_break examples/dam_break.toml gpu,cpu --particles 3000 --until 0.03 --frame-every 0.03"
  "hydrostatic examples/hydrostatic.toml gpu,cpu --particles 2000 --until 0.05 --frame-every 0.05"
  "inclined_slide examples/inclined_slide.toml gpu,cpu --particles 2500 --until 0.03 --frame-every 0.03"
  "poiseuille examples/poiseuille.toml gpu,cpu --until 0.05 --frame-every 0.05"
  "lock_exchange examples/lock_exchange.toml gpu,cpu --until 0.05 --frame-every 0.05"
  "parabolic_slope examples/parabolic_slope.toml gpu,cpu --particles 40000 --until 0.001 --frame-every 0.001"
  "alpine_gully examples/alpine_gully.toml gpu,cpu --particles 2000 --until 0.005 --frame-every 0.005"
  "powder_cloud examples/powder_cloud.toml gpu,cpu --particles 40000 --until 0.0002 --frame-every 0.0002"
  "thesis_fig501 examples/thesis_fig501.toml cpu --particles 1000 --until 0.005 --frame-every 0.005"
  "thesis_fig502 examples/thesis_fig502.toml cpu --particles 1000 --until 0.005 --frame-every 0.005"
  "thesis_fig503 examples/thesis_fig503.toml cpu --particles 1000 --until 0.005 --frame-every 0.005"
  "thesis_fig504 examples/thesis_fig504.toml cpu --particles 1000 --until 0.005 --frame-every 0.005"
)
fail=0
for c in "${cases[@]}"; do
  read -r name scene backends opts <<<"$c"
  for b in ${backends//,/ }; do
    for side in before after; do
      bin="$before"; [ "$side" = after ] && bin="$after"
      # The same command line on both sides (it is recorded in the log): the same scene
      # path and a log name relative to each side's directory.
      # shellcheck disable=SC2086
      (cd "$work/$side" && "$bin" simulate "$repo/$scene" -o "$name.$b.mcap" --force --quiet --backend "$b" $opts \
        >"$name.$b.out" 2>&1)
      echo $? >"$work/$side/$name.$b.rc"
    done
    rb=$(cat "$work/before/$name.$b.rc"); ra=$(cat "$work/after/$name.$b.rc")
    if [ "$rb" != "$ra" ]; then
      echo "compare_examples: $name ($b): exit $rb before, $ra after"; fail=1; continue
    fi
    if [ "$rb" != 0 ] && [ ! -s "$work/before/$name.$b.mcap" ]; then
      echo "compare_examples: $name ($b): refused on both sides: $(head -c 200 "$work/before/$name.$b.out")"; continue
    fi
    python3 scripts/compare_logs.py "$work/before/$name.$b.mcap" "$work/after/$name.$b.mcap" \
      | sed "s/^/$name ($b): /" || fail=1
  done
done
exit $fail
