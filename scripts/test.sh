#!/usr/bin/env bash
# The README's test command: set up, build, and run the whole suite with the Khronos validation
# layer on (any validation message fails a test) against real Vulkan (lavapipe where no GPU); then
# the tests that do not render again under AddressSanitizer and UndefinedBehaviorSanitizer, and
# each libFuzzer target for FUZZ_SECONDS (default 60).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh --test
# playwright-core for the browser test, at the version package-lock.json pins (it drives
# Debian's chromium; it downloads no browser of its own).
npm ci --prefix tests/browser --no-audit --no-fund --loglevel=error
# kubernetes-models (the Kubernetes API schemas) and yaml for the deploy/kubernetes check.
npm ci --prefix tests/deploy --no-audit --no-fund --loglevel=error
export SHOWROOM_VALIDATION=1
# Two renders at once compete for 2 cores on lavapipe: run tests one at a time.
ctest --test-dir build --output-on-failure --timeout 600

# The sanitizer build: only the targets whose tests do not render (lavapipe under ASan is slow).
export LSAN_OPTIONS="suppressions=$PWD/tests/lsan.supp" UBSAN_OPTIONS=print_stacktrace=1
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHOWROOM_SANITIZE=address,undefined >/dev/null
cmake --build build-asan --parallel "$(nproc)" --target test_protocol test_parsers test_gltf_import test_frame_graph test_shared_layout
ctest --test-dir build-asan --output-on-failure --timeout 600 -R '^(RenderParams|Text|MaterialOverride|Parsers|GltfImport|FrameGraph|SharedLayout)\.'

scripts/fuzz.sh "${FUZZ_SECONDS:-60}"
