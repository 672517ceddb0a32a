#!/usr/bin/env bash
# The README's run command: set up, build, and start showroomd on 127.0.0.1:8080 (flags pass through).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
exec build/bin/showroomd "$@"
