#!/usr/bin/env bash
# The lock-exchange gravity current (examples/lock_exchange.toml, 2-D) against Benjamin's
# (1968) Froude number Fr = U / sqrt(g' H) = 1/2 for a full-depth release (Shin, Dalziel &
# Linden 2004 measured 0.45-0.5), g' = g (rho+ - rho-)/rho+. Runs the scene on the CPU
# reference at the given spacings (default H/10, H/20, H/40), with the scene's numerics and
# with any extra `key = value` lines for [numerics] in EXTRA (for example
# EXTRA='reference_pressure = "none"'), fits the dense front's speed over
# T = t sqrt(g'/H) in [1, 2.5] and [2.5, 4] and prints Fr with the kinetic energy at the end.
# A measurement, not a test (tests/gravity_current.rs has the asserted ones); H/40 takes
# about 15 minutes on a 2-core machine.
#   bash scripts/lock_exchange_froude.sh [DX ...]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x target/release/powder ] || cargo build --release --locked
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
extra="${EXTRA:-}"
echo "| dx [m] | particles | Fr, T in [1, 2.5] | Fr, T in [2.5, 4] | KE at the end [J/m] |"
echo "|---|---|---|---|---|"
for dx in "${@:-0.01 0.005 0.0025}"; do
    sed -e "s/^spacing = .*/spacing = $dx/" examples/lock_exchange.toml > "$out/lock.toml"
    if [ -n "$extra" ]; then
        key="${extra%%=*}"
        key="${key// /}"
        # Drop the scene's own line for that key, then add the override under [numerics].
        sed -i -e "/^$key *=/d" -e "s/^\[numerics\]$/[numerics]\n$extra/" "$out/lock.toml"
    fi
    target/release/powder simulate "$out/lock.toml" -o "$out/lock.mcap" --force --backend cpu --quiet
    target/release/powder inspect "$out/lock.mcap" --csv "$out/lock.csv" --force > /dev/null
    python3 - "$out/lock.csv" "$dx" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
H, g = 0.1, 9.81 * (1.1 - 1.0) / 1.1
tu = math.sqrt(H / g)
def fr(a, b):
    pts = [(float(r["t"]) / tu, float(r["core_front"]) / H) for r in rows if a <= float(r["t"]) / tu <= b]
    n = len(pts)
    mt = sum(p[0] for p in pts) / n
    mx = sum(p[1] for p in pts) / n
    return sum((t - mt) * (x - mx) for t, x in pts) / sum((t - mt) ** 2 for t, _ in pts)
dx = float(sys.argv[2])
n = round(0.5 * 0.1 / dx**2)
print(f"| {dx} | {n} | {fr(1.0, 2.5):.3f} | {fr(2.5, 4.0):.3f} | {float(rows[-1]['kinetic_energy']):.2e} |")
PY
done
