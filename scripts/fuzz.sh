#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang 16, AddressSanitizer + UndefinedBehaviorSanitizer),
# replays each one's committed corpus (tests/fuzz/corpus), then runs it for SECONDS (default 60) from it. Exits non-zero
# on any finding; the input that caused it is left in build-fuzz/findings/.
#   scripts/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
scripts/install-deps.sh --fuzz
CC=clang-16 CXX=clang++-16 cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHOWROOM_FUZZ=ON \
  -DSHOWROOM_SANITIZE=address,undefined -DBUILD_TESTING=OFF >/dev/null
cmake --build build-fuzz --parallel "$(nproc)"
mkdir -p build-fuzz/findings
export LSAN_OPTIONS="suppressions=$PWD/tests/lsan.supp"
export ASAN_SYMBOLIZER_PATH=/usr/bin/llvm-symbolizer-16
export UBSAN_OPTIONS=print_stacktrace=1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
failed=()
for target in gltf bundle query stream_message; do
  mkdir -p "$work/$target"
  cp tests/fuzz/corpus/"$target"/* "$work/$target/"
  # The committed corpus first, each input once: what was found before stays fixed.
  if ! build-fuzz/bin/fuzz_"$target" -runs=0 -rss_limit_mb=3072 -malloc_limit_mb=1024 -timeout=30 -max_len=65536 \
       -artifact_prefix=build-fuzz/findings/"$target"- tests/fuzz/corpus/"$target" >"$work/$target.replay.log" 2>&1; then
    echo "fuzz_$target: FINDING in the committed corpus"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$work/$target.replay.log" | head -20
    failed+=("$target")
    continue
  fi
  # The per-request memory budget is 256 MiB in the targets: an allocation over 1 GiB is a finding.
  if build-fuzz/bin/fuzz_"$target" -max_total_time="$seconds" -rss_limit_mb=3072 -malloc_limit_mb=1024 -timeout=30 \
       -max_len=65536 -print_final_stats=1 -artifact_prefix=build-fuzz/findings/"$target"- "$work/$target" \
       >"$work/$target.log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$work/$target.log" | grep -o '[0-9]*$' || echo '?')
    echo "fuzz_$target: ${seconds} s, $runs inputs, no finding"
  else
    echo "fuzz_$target: FINDING"
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$work/$target.log" | head -20
    failed+=("$target")
  fi
done
[ ${#failed[@]} -eq 0 ] || { echo "fuzz: findings in ${failed[*]} (inputs in build-fuzz/findings/)"; exit 1; }
