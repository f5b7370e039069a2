#!/usr/bin/env bash
# Sets a Debian/Ubuntu machine up for powder: Mesa's lavapipe (a Vulkan driver on the CPU,
# so the GPU code path runs without a GPU), the Python test dependencies, and a release
# build. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1; then
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "setup: installing Mesa lavapipe (mesa-vulkan-drivers, libvulkan1)" >&2
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq mesa-vulkan-drivers libvulkan1 >/dev/null
fi

# Slurm and munge, for the throwaway single-node cluster of tests/sweep_slurm.rs; needs root.
if ! command -v slurmctld >/dev/null 2>&1 && { [ "$(id -u)" = 0 ] || sudo -n true 2>/dev/null; }; then
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    echo "setup: installing Slurm (slurm-wlm, munge) for tests/sweep_slurm.rs" >&2
    $SUDO bash scripts/slurm_cluster.sh install
fi

echo "setup: installing Python test dependencies (tests/python/requirements.txt)" >&2
python3 -m pip install -q --disable-pip-version-check -r tests/python/requirements.txt

echo "setup: building powder (release)" >&2
cargo build --release --locked
