#!/usr/bin/env bash
# The README's test command: set up, build, and run the whole suite with the Khronos validation
# layer on (any validation message fails a test) against real Vulkan (lavapipe where no GPU); then
# the tests that do not render again under AddressSanitizer and UndefinedBehaviorSanitizer, and
# each libFuzzer target over its committed corpus, then for FUZZ_SECONDS (default 15).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh --test
# playwright-core for the browser test, at the version package-lock.json pins (it drives
# Debian's chromium; it downloads no browser of its own).
npm ci --prefix tests/browser --no-audit --no-fund --loglevel=error
# kubernetes-models (the Kubernetes API schemas) and yaml for the deploy/kubernetes check.
npm ci --prefix tests/deploy --no-audit --no-fund --loglevel=error
export SHOWROOM_VALIDATION=1
# Two at a time: a test waiting on a socket or a browser overlaps one that renders; the few whose
# checks depend on having the machine to themselves say RUN_SERIAL (tests/CMakeLists.txt).
ctest --test-dir build --output-on-failure --timeout 600 -j2

# The sanitizer build: only the targets whose tests do not render (lavapipe under ASan is slow).
export LSAN_OPTIONS="suppressions=$PWD/tests/lsan.supp" UBSAN_OPTIONS=print_stacktrace=1
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHOWROOM_SANITIZE=address,undefined >/dev/null
cmake --build build-asan --parallel "$(nproc)" --target test_protocol test_parsers test_gltf_import test_frame_graph test_shared_layout
ctest --test-dir build-asan --output-on-failure --timeout 600 -R '^(RenderParams|Text|MaterialOverride|Parsers|GltfImport|FrameGraph|SharedLayout)\.'

# Every committed corpus input once, then a short timed run; scripts/fuzz.sh 600 is the long one.
scripts/fuzz.sh "${FUZZ_SECONDS:-15}"
