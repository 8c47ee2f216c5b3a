#!/usr/bin/env bash
# Runs the test suite: installs packages / builds when needed (tools/setup.sh), then ctest.
#   tools/test.sh                 every suite except the QEMU driver test (label vm)
#   tools/test.sh -L vm           only the VM test (after tools/setup.sh --with-vm-tests)
#   tools/test.sh -L splat ...    any ctest arguments
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cd build
if (($#)); then
  ctest --output-on-failure --timeout 900 -j "$(nproc)" "$@"
else
  ctest --output-on-failure --timeout 900 -j "$(nproc)" -LE vm
fi
