#!/usr/bin/env bash
# The lock-exchange gravity current (examples/lock_exchange.toml) against Benjamin's (1968)
# Froude number Fr = U / sqrt(g' H) = 1/2 for a full-depth release (Shin, Dalziel & Linden
# 2004 measured 0.45-0.5), g' = g (rho+ - rho-)/rho+. Runs the scene on the CPU reference at
# the given spacings (default: the scene's 1 cm, i.e. H/10, and H/20 in a thinner slab),
# fits the dense front's speed over 0.6-1.4 s and prints Fr with the kinetic energy at the
# end (a resting tank has none to gain: growth beyond the released potential energy,
# ~4e-5 J here, is a numerical instability). A measurement, not a test: see the README.
#   bash scripts/lock_exchange_froude.sh [DX ...]
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x target/release/powder ] || cargo build --release --locked
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
echo "| dx [m] | particles | U [m/s] | Fr | KE at 1.4 s [J] |"
echo "|---|---|---|---|---|"
for dx in "${@:-0.01 0.005}"; do
    # A periodic slab of 6 layers whatever dx is.
    z="$(awk -v d="$dx" 'BEGIN { print 6 * d }')"
    sed -e "s/^spacing = .*/spacing = $dx/" -e "s/, 0.06\]/, $z]/g" examples/lock_exchange.toml > "$out/lock.toml"
    target/release/powder simulate "$out/lock.toml" -o "$out/lock.mcap" --force --backend cpu --quiet
    target/release/powder inspect "$out/lock.mcap" --csv "$out/lock.csv" --force > /dev/null
    python3 - "$out/lock.csv" "$dx" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
pts = [(float(r["t"]), float(r["core_front"])) for r in rows if 0.6 <= float(r["t"]) <= 1.4]
n = len(pts)
mt = sum(p[0] for p in pts) / n
mx = sum(p[1] for p in pts) / n
u = sum((t - mt) * (x - mx) for t, x in pts) / sum((t - mt) ** 2 for t, _ in pts)
g = 9.81 * (1.1 - 1.0) / 1.1
fr = u / math.sqrt(g * 0.1)
ke = float(rows[-1]["kinetic_energy"])
dx = float(sys.argv[2])
print(f"| {dx} | {round(0.5 * 0.1 * 6 * dx / dx**3)} | {u:.4f} | {fr:.3f} | {ke:.2e} |")
PY
done
