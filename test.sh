#!/usr/bin/env bash
# Runs every test of the workspace. Does its own set-up on a fresh Debian machine: where no Vulkan driver is
# installed and it runs as root, it installs Mesa's software Vulkan driver (llvmpipe) for the rendering tests.
set -euo pipefail
cd "$(dirname "$0")"

have_vulkan_driver() {
    compgen -G "/usr/share/vulkan/icd.d/*.json" >/dev/null || compgen -G "/etc/vulkan/icd.d/*.json" >/dev/null
}

if ! have_vulkan_driver; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "test.sh: no Vulkan driver found; installing mesa-vulkan-drivers (software rendering)"
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers libvulkan1 >/dev/null
    else
        echo "test.sh: no Vulkan driver found and not root: GPU tests will report no adapter" >&2
    fi
fi

if ! command -v cargo >/dev/null; then
    echo "test.sh: cargo is not installed; install a Rust toolchain (rustup) first" >&2
    exit 1
fi

cargo test --workspace --locked
