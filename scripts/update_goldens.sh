#!/usr/bin/env bash
# Regenerates the golden curves under tests/golden/, on purpose: after a change that is
# meant to move a result (new physics, a better default, an edited example scene). Every
# scene in tests/golden/scenes.txt (or only the NAMEs given) is run on the GPU path and its
# golden rewritten. Review `git diff tests/golden/` before committing: each changed number
# is a sample that moved, and the commit message should say why.
#
#   bash scripts/update_goldens.sh [NAME...]
#
# Make them on Mesa lavapipe (what CI runs): then CI reproduces them bit for bit and the
# bands only have to absorb other backends. On another adapter the script warns.
set -euo pipefail
cd "$(dirname "$0")/.."

export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"

cargo build --release --quiet
powder="$PWD/target/release/powder"
work="target/goldens"
mkdir -p "$work"

want=" $* "
found=0
while IFS= read -r line; do
    line="${line%%#*}"
    [ -n "${line// /}" ] || continue
    sim="${line%%|*}"
    gold=""
    [ "$sim" = "$line" ] || gold="${line#*|}"
    read -r name scene opts <<<"$sim"
    if [ $# -gt 0 ] && [[ "$want" != *" $name "* ]]; then
        continue
    fi
    found=$((found + 1))
    echo "update_goldens: $name: powder simulate $scene $opts" >&2
    # shellcheck disable=SC2086  # options are words
    "$powder" simulate "$scene" -o "$work/$name.mcap" --force --backend gpu --quiet $opts
    # shellcheck disable=SC2086
    "$powder" golden "$work/$name.mcap" -o "tests/golden/$name.json" --force $gold
    "$powder" check "$work/$name.mcap" --golden "tests/golden/$name.json" >/dev/null
    if ! grep -q '"adapter": "llvmpipe' "tests/golden/$name.json"; then
        echo "update_goldens: warning: $name was made on $(grep -m1 '"adapter"' "tests/golden/$name.json" | sed 's/^ *//'), not Mesa lavapipe (llvmpipe), which CI runs" >&2
    fi
done < tests/golden/scenes.txt

if [ "$found" = 0 ]; then
    echo "update_goldens: no scene called $* in tests/golden/scenes.txt" >&2
    exit 2
fi
echo "update_goldens: $found golden(s) written; review with: git diff --stat tests/golden/" >&2
