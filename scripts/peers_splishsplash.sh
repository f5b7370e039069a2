#!/usr/bin/env bash
# powder beside SPlisHSPlasH (WCSPH, DFSPH) on the same dam break, same particle count, same
# machine, one run: see scripts/peers_splishsplash.py. Installs PyPI pysplishsplash (and
# mcap) if missing. Usage: scripts/peers_splishsplash.sh [--n 14 [20 ...]] [--layers 8] [--T 2]
# [--gpu] [--closed-box] (the closed 3-D box) [--alternate N] (with --closed-box: only
# powder's dfsph and SPlisHSPlasH DFSPH, alternated N rounds, each round's ratio). Each code
# runs with its own recommended settings; exits 1 if a code's front is not sane.
set -euo pipefail
cd "$(dirname "$0")/.."
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"
[ -x target/release/powder ] || cargo build --release --locked
python3 -c "import pySPlisHSPlasH, mcap" 2>/dev/null || python3 -m pip install -q pysplishsplash==2.19.0 mcap==1.6.0
# The wheel bundles its own libGLdispatch, which crashes at import beside Mesa's libGLX;
# loading the system's first avoids that (no GL is used: the simulator runs headless).
for lib in /lib/x86_64-linux-gnu/libGLdispatch.so.0 /usr/lib/x86_64-linux-gnu/libGLdispatch.so.0; do
    [ -e "$lib" ] && export LD_PRELOAD="$lib${LD_PRELOAD:+:$LD_PRELOAD}" && break
done
# SPlisHSPlasH logs to stdout; keep this script's table and SPlisHSPlasH's own split of its
# step time (printed after each of its runs, WCSPH first).
python3 scripts/peers_splishsplash.py "$@" | grep -E '^(\||dam break|closed-box dam break|powder dfsph takes|NOT SANE|every front|$|Average time: (SimStep|neighborhood_search))' | cat -s
exit "${PIPESTATUS[0]}"
