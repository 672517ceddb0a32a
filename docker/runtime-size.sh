#!/usr/bin/env bash
# The runtime stage of docker/Dockerfile, built without a container engine (where `docker build`
# cannot run): a Debian 12 minbase file system by debootstrap, trimmed like debian:12-slim (no
# docs, man pages or locales), the runtime packages of install-deps.sh --runtime, and the
# programs of build/bin stripped. Prints the size of each layer. Needs root and debootstrap.
#   docker/runtime-size.sh [ROOTFS]      (default /tmp/showroom-rootfs; reused when it exists)
set -euo pipefail
cd "$(dirname "$0")/.."
root="${1:-/tmp/showroom-rootfs}"
mib() { du -sx --block-size=1M "$1" | cut -f1; }
if [ ! -x "$root/bin/sh" ]; then
  debootstrap --variant=minbase bookworm "$root" http://deb.debian.org/debian >/dev/null
fi
# debian:12-slim's dpkg filter (the docker-debian-artifacts' slim variant).
cat > "$root/etc/dpkg/dpkg.cfg.d/slim" <<'CFG'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-exclude /usr/share/groff/*
path-exclude /usr/share/lintian/*
path-exclude /usr/share/linda/*
CFG
find "$root/usr/share/doc" -mindepth 2 ! -name copyright -delete 2>/dev/null || true
rm -rf "$root/usr/share/man" "$root/usr/share/info" "$root/usr/share/locale" "$root/var/cache/apt/archives/"*.deb
rm -rf "$root/var/lib/apt/lists/"*
base=$(mib "$root")
cp scripts/install-deps.sh "$root/tmp/install-deps.sh"
mount -t proc proc "$root/proc" 2>/dev/null || true
chroot "$root" /tmp/install-deps.sh --runtime >/dev/null
umount "$root/proc" 2>/dev/null || true
rm -rf "$root/var/lib/apt/lists/"* "$root/var/cache/apt/"*.bin "$root/var/cache/apt/archives/"*.deb "$root/tmp/install-deps.sh"
with_packages=$(mib "$root")
mkdir -p "$root/usr/local/bin"
for p in showroomd showroom-batch showroom-render; do strip -o "$root/usr/local/bin/$p" "build/bin/$p"; done
programs=$(du -c --block-size=1M "$root"/usr/local/bin/* | tail -1 | cut -f1)
total=$(mib "$root")
echo "runtime-size: base (minbase, slimmed) ${base} MiB; runtime packages +$((with_packages - base)) MiB; programs ${programs} MiB; total ${total} MiB"
