#!/usr/bin/env bash
# Sets up facecap on Debian 12: installs every Debian package it needs (apt-get) and the npm
# package with the MediaPipe canonical face, then configures and builds in Release.
# Idempotent: packages already present are not reinstalled, the build is incremental.
#
#   scripts/setup.sh            install + build
#   scripts/setup.sh --no-build install only
#   BUILD_DIR=... JOBS=... scripts/setup.sh
set -euo pipefail

cd "$(dirname "$0")/.."
ROOT=$(pwd)
BUILD_DIR=${BUILD_DIR:-$ROOT/build}
JOBS=${JOBS:-2}
BUILD=1
for arg in "$@"; do
  case "$arg" in
    --no-build) BUILD=0 ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

# Debian packages: toolchain, the libraries facecap links, and the programs its stages call.
PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev libopenmesh-dev libtbb-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libspdlog-dev libfmt-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcgal-dev libgmp-dev libmpfr-dev
  libceres-dev libopencv-dev libopencv-contrib-dev colmap libsqlite3-dev
  libblas3 liblapack3  # the reference BLAS/LAPACK facecap's binaries run with (CMakeLists.txt)
  libdlib-dev libdlib-data libtinygltf-dev libnanoflann-dev
  libegl-dev libgl-dev libegl-mesa0 libgbm1 libpng-dev
  chromium  # the report's rendering test (headless, tests/app/run_cli_test.cc)
  clang libclang-rt-14-dev time  # the libFuzzer targets of the readers (scripts/fuzz.sh)
  blender python3-numpy  # the exporters' client test (tests/export/export_blender_test.cc)
)
# Node.js and npm only where no npm is on the PATH (a machine may carry a newer Node.js).
if ! command -v npm >/dev/null 2>&1; then PACKAGES+=(nodejs npm); fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#PACKAGES[@]} Debian packages are installed"
fi

# The MediaPipe canonical face mesh (Apache-2.0), read by facecap's own code (capture/).
MEDIAPIPE="@mediapipe/face_mesh@0.4.1657299874"
if [ ! -f "$ROOT/node_modules/@mediapipe/face_mesh/package.json" ]; then
  echo "setup: installing npm package $MEDIAPIPE into $ROOT/node_modules"
  mkdir -p "$ROOT/node_modules"
  (cd "$ROOT" && npm install --no-save --no-audit --no-fund --loglevel=error "$MEDIAPIPE")
else
  echo "setup: npm package $MEDIAPIPE is installed"
fi

if [ "$BUILD" -eq 1 ]; then
  echo "setup: building facecap (Release) in $BUILD_DIR with $JOBS jobs"
  cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$BUILD_DIR" -j "$JOBS"
  echo "setup: done; the executable is $BUILD_DIR/facecap"
fi
