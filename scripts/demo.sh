#!/usr/bin/env bash
# Sets up facecap (packages and build) and runs the built-in demo.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
build/facecap demo --out demo
