#!/usr/bin/env bash
# Sets up facecap (packages and build), renders the default synthetic capture session
# (configs/synth/default.yaml) into demo/session/ unless it is there, and runs the whole chain on
# it: capture -> reconstruct -> landmarks -> select -> evaluate -> report. Ends with the path of
# the report. Running it again skips every stage whose inputs and options are unchanged.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
build/facecap demo --out demo
