#!/usr/bin/env bash
# Installs the Khronos glTF-Validator (npm `gltf-validator`) into target/gltf-validator when node and npm are
# present, and prints the NODE_PATH that lets scripts/gltf_validate.js find it. Sourced by test.sh (fail-soft: no
# node, npm or network means the validator test says it did not run); run on its own it also runs that test.
gltf_validator_path() {
    local dir
    dir="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/target/gltf-validator"
    if [ -d "$dir/node_modules/gltf-validator" ]; then
        echo "$dir/node_modules"
        return 0
    fi
    command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || return 1
    mkdir -p "$dir"
    if timeout 120 npm install --prefix "$dir" --no-audit --no-fund --silent gltf-validator@2.0.0-dev.3.10 >&2; then
        echo "$dir/node_modules"
    else
        return 1
    fi
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
    set -euo pipefail
    cd "$(dirname "$0")/.."
    NODE_PATH="$(gltf_validator_path)" || { echo "node/npm or the registry is not reachable" >&2; exit 1; }
    export NODE_PATH
    cargo test -p scenegraph --test integration gltf_roundtrip::exports_pass_the_khronos_validator -- --nocapture
fi
