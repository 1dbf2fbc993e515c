#!/usr/bin/env bash
# README command 1: set up a fresh Debian 12 machine, build (Release), run the main job:
# the end-to-end demo on the built-in simulated robot, DDS on loopback.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
JOBS="${KABOUM_JOBS:-2}"
cmake --preset release >/dev/null
cmake --build --preset release -j"$JOBS" --target kaboum kaboumd kaboum-exec
exec ./build/release/client/kaboum demo "$@"
