#!/usr/bin/env bash
# Runs the demo: generated terrain with rain, in a window when a display is there, else headless into frame.png.
# Does its own set-up on a fresh Debian machine (scripts/setup.sh): the software Vulkan driver when no GPU driver is
# installed, and the X client libraries winit loads. Arguments go to the viewer (see ./demo.sh --help).
set -euo pipefail
cd "$(dirname "$0")"
source scripts/setup.sh
setup_runtime libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0
exec cargo run --release --locked -p viewer -- "$@"
