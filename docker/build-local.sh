#!/usr/bin/env bash
# Builds docker/Dockerfile on this machine and runs the image it makes: GET /healthz, a render, and
# showroom-batch over a mounted folder, as uid 10001 on a read-only root. Prints the image's size
# and the build's time. Not part of CI (the build compiles showroomd in a container: long).
#   docker/build-local.sh [--no-build] [TAG]     (default showroom:local; --no-build: run the image built last)
# The engine: docker or podman where one runs; else buildah (Debian's; as root, --isolation
# chroot --storage-driver vfs), with debian:12 and debian:12-slim made by debootstrap when no
# registry gives them (../shared/notes/tools.md). Under buildah the image runs in a chroot of its
# own file system, bind-mounted read-only, with the host's network (loopback).
set -euo pipefail
cd "$(dirname "$0")/.."
build=1
[ "${1:-}" = --no-build ] && { build=0; shift; }
tag="${1:-showroom:local}"
work="${BUILD_LOCAL_DIR:-/tmp/showroom-build-local}"
port="${BUILD_LOCAL_PORT:-18080}"
mkdir -p "$work"
say() { echo "build-local: $*"; }
secs() { echo $(( $(date +%s) - $1 )); }

engine=buildah
if command -v docker >/dev/null && docker info >/dev/null 2>&1; then engine=docker
elif command -v podman >/dev/null && podman info >/dev/null 2>&1; then engine=podman
fi
say "engine: $engine"

# The files showroom-batch renders from the mounted folder: the embedded scene at 64x64.
jobs="$work/batch"
rm -rf "$jobs" && mkdir -p "$jobs/out"
cat > "$jobs/manifest.json" <<'JSON'
{"scenes": {"default": "builtin:default"},
 "jobs": [{"name": "default", "scene": "default", "width": 64, "height": 64, "quality": "draft"}]}
JSON
chmod -R a+rwX "$jobs"

check_answers() {  # $1: base URL; a health check and a render through it
  local url="$1"
  for _ in $(seq 1 120); do curl -fsS -o /dev/null "$url/healthz" 2>/dev/null && break; sleep 0.5; done
  say "GET /healthz: $(curl -fsS "$url/healthz" | head -c 300)"
  curl -fsS -o "$work/render.png" -D "$work/render.headers" "$url/v1/render?width=128&height=96"
  say "GET /v1/render: $(stat -c %s "$work/render.png") bytes, $(file -b "$work/render.png" 2>/dev/null || head -c 8 "$work/render.png" | od -An -c)"
  grep -i '^server-timing' "$work/render.headers" | head -c 300 || true
  echo
}

if [ "$engine" != buildah ]; then
  t0=$(date +%s)
  "$engine" build -f docker/Dockerfile -t "$tag" .
  say "built $tag in $(secs "$t0") s"
  "$engine" image inspect "$tag" --format 'build-local: image size {{.Size}} bytes'
  name="showroom-build-local-$$"
  "$engine" run -d --rm --name "$name" --read-only --tmpfs /tmp --user 10001 -p "127.0.0.1:$port:8080" "$tag" >/dev/null
  trap '"$engine" stop "$name" >/dev/null 2>&1 || true' EXIT
  check_answers "http://127.0.0.1:$port"
  "$engine" run --rm --read-only --tmpfs /tmp --user 10001 -v "$jobs:/work" "$tag" \
    showroom-batch /work/manifest.json --out /work/out
  say "showroom-batch wrote: $(cd "$jobs/out" && ls | tr '\n' ' ')"
  exit 0
fi

[ "$(id -u)" -eq 0 ] || { echo "build-local: buildah here needs root" >&2; exit 1; }
for tool in buildah debootstrap; do
  command -v "$tool" >/dev/null || { say "installing $tool"; DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$tool"; }
done
B=(buildah --storage-driver vfs)

# The bases the Dockerfile's FROM lines name, made locally when the store lacks them.
if ! "${B[@]}" inspect --type image debian:12 >/dev/null 2>&1; then
  t0=$(date +%s)
  mirror=$(cat /etc/apt/sources.list.d/*.sources /etc/apt/sources.list 2>/dev/null | grep -oE 'https?://[^ ]*/debian/?$' | head -1 || true)
  rm -rf "$work/rootfs"
  debootstrap --variant=minbase bookworm "$work/rootfs" "${mirror:-http://deb.debian.org/debian}" >/dev/null
  rm -rf "$work/rootfs/var/lib/apt/lists/"* "$work/rootfs/var/cache/apt/archives/"*.deb
  make_base() {  # $1: image name, $2: a command run in the copied tree first
    local c m
    c=$("${B[@]}" from scratch)
    m=$("${B[@]}" mount "$c")
    cp -a "$work/rootfs/." "$m/"
    (cd "$m" && eval "$2")
    "${B[@]}" umount "$c" >/dev/null
    "${B[@]}" config --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin --cmd bash "$c"
    "${B[@]}" commit -q "$c" "$1" >/dev/null
    "${B[@]}" rm "$c" >/dev/null
  }
  make_base debian:12 true
  # debian:12-slim: the docker-debian-artifacts' slim filter (no docs, man pages, locales).
  make_base debian:12-slim 'printf "%s\n" "path-exclude /usr/share/doc/*" "path-include /usr/share/doc/*/copyright" \
      "path-exclude /usr/share/man/*" "path-exclude /usr/share/info/*" "path-exclude /usr/share/locale/*" \
      "path-exclude /usr/share/groff/*" "path-exclude /usr/share/lintian/*" > etc/dpkg/dpkg.cfg.d/docker-slim;
    find usr/share/doc -mindepth 2 ! -name copyright -delete 2>/dev/null || true;
    rm -rf usr/share/man/* usr/share/info/* usr/share/locale/*'
  say "made debian:12 and debian:12-slim by debootstrap in $(secs "$t0") s"
fi

t0=$(date +%s)
[ "$build" = 1 ] && "${B[@]}" bud --isolation chroot --pull=never --layers=false -f docker/Dockerfile -t "$tag" .
build_s=$(secs "$t0")
size=$("${B[@]}" images --format '{{.Size}}' "$tag" 2>/dev/null | head -1)
[ "$build" = 1 ] && say "built $tag in $build_s s"

# Run it: its own root, read-only, as uid 10001, with /proc, /dev, and /tmp (a tmpfs) as a
# container engine gives them, and the batch folder mounted at /work.
c=$("${B[@]}" from --pull=never "$tag")
m=$("${B[@]}" mount "$c")
root="$work/run-root"
mkdir -p "$root"
cleanup() {
  set +e  # every step, whatever the one before it returned
  [ -n "${daemon:-}" ] && kill "$daemon" 2>/dev/null && wait "$daemon" 2>/dev/null
  # Private first: an unmount under the /dev bind must not reach the host's /dev.
  mount --make-rprivate "$root" 2>/dev/null || true
  for p in work tmp dev/pts dev/shm dev/mqueue dev proc ""; do
    # /dev/pts and /dev/shm can be there twice (the rbind took the host's and their peers').
    while mountpoint -q "$root/$p"; do umount "$root/$p" 2>/dev/null || { umount -l "$root/$p"; break; }; done
  done
  "${B[@]}" umount "$c" >/dev/null 2>&1 || true
  "${B[@]}" rm "$c" >/dev/null 2>&1 || true
}
trap cleanup EXIT
mkdir -p "$m/work"  # the mount point, as an engine makes it in the container's layer
mount --bind "$m" "$root"
mount -o remount,bind,ro "$root"
mount -t proc proc "$root/proc"
mount --rbind /dev "$root/dev"
mount --make-rslave "$root/dev"  # the host's mounts reach it, none of its unmounts reach the host
mount -t tmpfs -o size=256m tmpfs "$root/tmp"
mount --bind "$jobs" "$root/work"
touch "$root/probe" 2>/dev/null && { say "the root is writable: not what was asked"; exit 1; }
say "root file system read-only: a write to / was refused"
# The image's environment (its ENV lines), as an engine gives it to the process.
mapfile -t image_env < <("${B[@]}" inspect --type image --format '{{range .OCIv1.Config.Env}}{{println .}}{{end}}' "$tag" | sed '/^$/d')
say "the image's environment: ${image_env[*]}"
in_image() { env -i HOME=/var/lib/showroom "${image_env[@]}" /usr/sbin/chroot --userspec=10001:10001 "$root" "$@"; }
in_image id
if curl -fsS -o /dev/null --max-time 1 "http://127.0.0.1:$port/healthz" 2>/dev/null; then
  say "something already answers on port $port (BUILD_LOCAL_PORT): stop it first"; exit 1
fi
# Not through in_image: a function run in the background is a subshell, and $! would be its pid.
env -i HOME=/var/lib/showroom "${image_env[@]}" /usr/sbin/chroot --userspec=10001:10001 "$root" \
  showroomd --host 127.0.0.1 --port "$port" > "$work/daemon.log" 2>&1 &
daemon=$!
check_answers "http://127.0.0.1:$port"
in_image showroom-batch /work/manifest.json --out /work/out
say "showroom-batch wrote: $(cd "$jobs/out" && ls | tr '\n' ' ')"
say "image $tag: ${size:-?} uncompressed$([ "$build" = 1 ] && echo ", built in $build_s s" || true)"
