#!/usr/bin/env bash
# Runs every test of the workspace. Does its own set-up on a fresh Debian machine, as root: where no Vulkan driver
# is installed it installs Mesa's software Vulkan driver (llvmpipe) for the rendering tests, and it installs Xvfb,
# xdotool and the X client libraries winit loads, for the window tests.
set -euo pipefail
cd "$(dirname "$0")"

have_vulkan_driver() {
    compgen -G "/usr/share/vulkan/icd.d/*.json" >/dev/null || compgen -G "/etc/vulkan/icd.d/*.json" >/dev/null
}

missing=()
if ! have_vulkan_driver; then
    missing+=(mesa-vulkan-drivers libvulkan1)
fi
if command -v dpkg >/dev/null; then
    for p in xvfb xdotool libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0; do
        dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
    done
fi
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
        echo "test.sh: installing ${missing[*]}"
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    else
        echo "test.sh: missing ${missing[*]} and not root: rendering or window tests will fail" >&2
    fi
fi

if ! command -v cargo >/dev/null; then
    echo "test.sh: cargo is not installed; install a Rust toolchain (rustup) first" >&2
    exit 1
fi

cargo test --workspace --locked
