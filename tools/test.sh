#!/usr/bin/env bash
# Runs the test suite: installs packages / builds when needed (tools/setup.sh), then ctest.
#   tools/test.sh [ctest arguments...]      e.g. tools/test.sh -L splat
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cd build
ctest --output-on-failure --timeout 900 -j "$(nproc)" "$@"
