#!/usr/bin/env bash
# docker/Dockerfile's runtime stage has only install-deps.sh --runtime's packages: every shared
# library the shipped programs link (objdump NEEDED) must come from one of them or from what they
# pull in (or from the base image's essential packages), so that a new library is not forgotten
# there. Then the Dockerfile itself: a runtime stage with no compiler, a non-root user, and a
# HEALTHCHECK on /healthz. Runs where no container engine does.
#   runtime_packages.sh BIN...
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
dockerfile="$root/docker/Dockerfile"
mapfile -t listed < <("$root/scripts/install-deps.sh" --runtime --list)
# The closure of the listed packages' dependencies (Depends and Pre-Depends), and the essential set.
closure=$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks --no-replaces --no-enhances \
            "${listed[@]}" 2>/dev/null | sed -n 's/^ *\(Pre\)\?Depends: <\?\([^>]*\)>\?$/\2/p; /^[a-z0-9]/p' | sort -u)
[ -n "$closure" ] || { echo "FAIL: apt-cache knows none of ${listed[*]} (apt-get update?)"; exit 1; }
essential=$(dpkg-query -W -f='${Package} ${Essential} ${Priority}\n' | awk '$2=="yes" || $3=="required" {print $1}')
fail=0
for bin in "$@"; do
  for lib in $(objdump -p "$bin" | awk '/NEEDED/{print $2}'); do
    path=$(ldconfig -p | awk -v l="$lib" '$1==l && !f {print $NF; f=1}')
    [ -n "$path" ] || { echo "FAIL: $bin needs $lib, which ldconfig does not know"; fail=1; continue; }
    real=$(readlink -f "$path")
    # usrmerge: dpkg may know the file under /lib rather than /usr/lib, or by its link's name.
    pkg=$( { dpkg -S "$real" || dpkg -S "${real#/usr}" || dpkg -S "$path" || dpkg -S "/usr$path" || true; } 2>/dev/null |
           head -1 | cut -d: -f1)
    [ -n "$pkg" ] || { echo "FAIL: no package owns $path ($lib of $bin)"; fail=1; continue; }
    if grep -qx "$pkg" <<<"$closure" || grep -qx "$pkg" <<<"$essential"; then
      echo "ok: $(basename "$bin") -> $lib ($pkg)"
    else
      echo "FAIL: $(basename "$bin") links $lib from $pkg, which install-deps.sh --runtime neither lists nor pulls in"
      fail=1
    fi
  done
done
# The runtime stage: the last FROM to the end of the file.
# Continuation lines joined, comments dropped.
runtime=$(sed -e :a -e '/\\$/N; s/\\\n//; ta' "$dockerfile" | grep -v '^ *#' |
          awk '/^FROM /{stage=""} {stage=stage $0 "\n"} END{printf "%s", stage}')
check() { if grep -Eq "$1" <<<"$runtime"; then echo "ok: runtime stage: $2"; else echo "FAIL: runtime stage: $2"; fail=1; fi; }
check '^FROM debian:12-slim' "starts from debian:12-slim"
check 'install-deps\.sh --runtime' "installs install-deps.sh --runtime"
check '^USER [a-z]' "runs as a named non-root user"
check '^HEALTHCHECK .*/healthz' "has a HEALTHCHECK on /healthz"
check '^COPY --from=build' "copies the programs from the build stage"
if grep -E '^RUN ' <<<"$runtime" | grep -Eq '(^RUN +|&& *)[^ ]*install-deps\.sh *(--test|--fuzz)? *(&&|$)|build-essential|g\+\+|[a-z0-9]-dev( |$)|cmake'; then
  echo "FAIL: runtime stage installs a compiler or -dev packages"; fail=1
else
  echo "ok: runtime stage: no compiler, no -dev package"
fi
[ "$(grep -c '^FROM ' "$dockerfile")" -ge 2 ] && echo "ok: multi-stage" || { echo "FAIL: not multi-stage"; fail=1; }
exit $fail
