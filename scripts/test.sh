#!/usr/bin/env bash
# The README's test command: set up, build, and run the whole suite with the Khronos validation
# layer on (any validation message fails a test) against real Vulkan (lavapipe where no GPU).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh --test
# playwright-core for the browser test, at the version package-lock.json pins (it drives
# Debian's chromium; it downloads no browser of its own).
npm ci --prefix tests/browser --no-audit --no-fund --loglevel=error
export SHOWROOM_VALIDATION=1
# Two renders at once compete for 2 cores on lavapipe: run tests one at a time.
ctest --test-dir build --output-on-failure --timeout 600
