#!/usr/bin/env bash
# Installs every Debian 12 package KABouM needs to build, test and run. Idempotent and
# non-interactive; run as root (or with sudo available). Only apt-get is assumed.
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential cmake ninja-build pkg-config git ccache ca-certificates
  # formatting and lint checks in CI (.ci/check_format.sh, .clang-format; .ci/check_tidy.sh, .clang-tidy)
  clang-format clang-tidy
  # design card
  libeigen3-dev libfcl-dev libccd-dev libassimp-dev liburdfdom-dev libtinyxml-dev
  cyclonedds-dev cyclonedds-tools libddsc0debian
  nlohmann-json3-dev libspdlog-dev libgtest-dev libgmock-dev libbenchmark-dev
  # well-kept extras: Qhull (robust convex hulls), CLI11 (CLIs), libsystemd (sd_notify)
  libqhull-dev libcli11-dev libsystemd-dev
  # OMPL 1.5.2: sampling-based planners (RRTConnect) for transit motions in clutter
  libompl-dev
  # link dependencies that Debian's assimp and Cyclone CMake configs name but do not pull in
  zlib1g-dev libminizip-dev libssl-dev
  # test data from Debian (real meshes), openssl (test PKI for DDS Security), iproute2
  # (the partition fault test takes loopback down and up in a private network namespace)
  assimp-testmodels openssl iproute2
  # systemd-analyze (unit verification in the tests)
  systemd
  # fuzzing / sanitizer runtime
  clang libclang-rt-14-dev
  # the 3D view: its HTTP server (cpp-httplib), headless Chromium for the page's browser test,
  # assimp's command line (the test reads the glTF export with `assimp info`)
  libcpp-httplib-dev chromium assimp-utils
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "deploy/setup.sh: needs root (or sudo) to install packages" >&2; exit 1; fi
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# npm (and node) for the page's three.js: Debian's npm unless a node with npm is installed.
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -eq 0 ]; then
  echo "deploy/setup.sh: all ${#PACKAGES[@]} packages already installed"
else
  echo "deploy/setup.sh: installing ${#missing[@]} packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  echo "deploy/setup.sh: done"
fi

# The page's JavaScript packages, exactly as web/package-lock.json pins them (into
# web/node_modules, which is not part of the project; CMake installs three.js from there).
web="$(cd "$(dirname "$0")/.." && pwd)/web"
if [ -f "$web/package-lock.json" ] && ! cmp -s "$web/package-lock.json" "$web/node_modules/.kaboum-lock"; then
  echo "deploy/setup.sh: npm ci in web/"
  (cd "$web" && npm ci --no-audit --no-fund --loglevel=error >/dev/null &&
     cp package-lock.json node_modules/.kaboum-lock)
fi
