#!/usr/bin/env bash
# The README's test command: set up, build, and run the whole suite with the Khronos validation
# layer on (any validation message fails a test) against real Vulkan (lavapipe where no GPU).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
export SHOWROOM_VALIDATION=1
# Two renders at once compete for 2 cores on lavapipe: run tests one at a time.
ctest --test-dir build --output-on-failure --timeout 600 "$@"
