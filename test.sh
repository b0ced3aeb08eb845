#!/usr/bin/env bash
# Runs every test of the workspace. Does its own set-up on a fresh Debian machine (scripts/setup.sh): the software
# Vulkan driver for the rendering tests, Xvfb, xdotool and the X client libraries for the window tests.
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
setup_runtime xvfb xdotool libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0
# The Khronos glTF-Validator for the export test, where node and npm can fetch it (the test says when it cannot).
source scripts/validate_gltf.sh
if NODE_PATH="$(gltf_validator_path)"; then export NODE_PATH; fi
cargo test --workspace --locked
