#!/usr/bin/env bash
# Runs every test: the Rust suite (unit and integration, GPU path on whatever Vulkan
# adapter is present, Mesa lavapipe in CI) and the independent Python reader of the logs.
set -euo pipefail
cd "$(dirname "$0")/.."

# Without a Vulkan driver wgpu would fall back to GL, which is not bit-exact.
export WGPU_BACKEND="${WGPU_BACKEND:-vulkan}"
# Mesa complains on stderr when this is unset.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/powder-xdg-$(id -u)}"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"

cargo test --release --locked
POWDER_BIN="$PWD/target/release/powder" python3 -m pytest -q tests/python
