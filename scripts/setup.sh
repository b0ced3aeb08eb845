#!/usr/bin/env bash
# Shared set-up of the README's two commands (sourced by demo.sh and test.sh). On a fresh Debian machine, as root:
# where no Vulkan driver is installed it installs Mesa's software Vulkan driver (llvmpipe); it installs Xvfb,
# xdotool and the X client libraries winit loads. Not root: it names the one command to run. It also gives the
# process a private XDG runtime directory when none is set (winit and Mesa complain otherwise).

have_vulkan_driver() {
    compgen -G "/usr/share/vulkan/icd.d/*.json" >/dev/null || compgen -G "/etc/vulkan/icd.d/*.json" >/dev/null
}

setup_runtime() {
    local missing=()
    if ! have_vulkan_driver; then
        missing+=(mesa-vulkan-drivers libvulkan1)
    fi
    if command -v dpkg >/dev/null; then
        for p in "$@"; do
            dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
        done
    fi
    if [ ${#missing[@]} -gt 0 ]; then
        if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
            echo "setup: installing ${missing[*]}"
            export DEBIAN_FRONTEND=noninteractive
            apt-get update -qq
            apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
        else
            echo "setup: missing ${missing[*]}; run: sudo apt-get install ${missing[*]}" >&2
        fi
    fi
    if ! command -v cargo >/dev/null; then
        echo "setup: cargo is not installed; install a Rust toolchain (rustup) first" >&2
        exit 1
    fi
    if [ -z "${XDG_RUNTIME_DIR:-}" ] || [ ! -d "${XDG_RUNTIME_DIR}" ]; then
        XDG_RUNTIME_DIR=$(mktemp -d "${TMPDIR:-/tmp}/xdg-runtime-XXXXXX")
        export XDG_RUNTIME_DIR
    fi
}
