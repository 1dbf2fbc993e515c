#!/usr/bin/env bash
# README command 2: set up a fresh Debian 12 machine, build (Release), run every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/setup.sh
JOBS="${KABOUM_JOBS:-2}"
cmake --preset release >/dev/null
cmake --build --preset release -j"$JOBS"
ctest --preset release -j"$JOBS"
