#!/usr/bin/env bash
# Installs the Debian packages (--test: the test ones too), configures with CMake + Ninja and builds everything into build/bin/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh "$@"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build --parallel "$(nproc)"
