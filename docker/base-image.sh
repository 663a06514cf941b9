#!/usr/bin/env bash
# Build the runtime image's base without a registry: a debootstrap'd Debian bookworm minbase,
# pruned, imported into podman as localhost/debian:bookworm-minbase (the RUNTIME_BASE of
# docker/Dockerfile's runtime-prebuilt target). Needs root, debootstrap, podman and the network to
# a Debian mirror (about 40 MB of packages). Does nothing when the image exists (FORCE=1 rebuilds).
#
#   bash docker/base-image.sh
#
# Environment: IMAGE (default localhost/debian:bookworm-minbase), MIRROR (default
# http://deb.debian.org/debian), WORK (the root file system's directory while it is built, about
# 200 MB, removed afterwards; default: under /dev/shm when it has 1 GiB free, which spares the
# disk, else target/container/rootfs).
set -euo pipefail
cd "$(dirname "$0")/.."

IMAGE=${IMAGE:-localhost/debian:bookworm-minbase}
MIRROR=${MIRROR:-http://deb.debian.org/debian}
if [[ -z "${WORK:-}" ]]; then
  if [[ -w /dev/shm ]] && (( $(df --output=avail -k /dev/shm 2>/dev/null | tail -1 || echo 0) > 1048576 )); then
    WORK=/dev/shm/splinetrack-minbase
  else
    WORK=target/container/rootfs
  fi
fi

if [[ -z "${FORCE:-}" ]] && podman image exists "$IMAGE"; then
  echo "base image $IMAGE exists"
  exit 0
fi

# debootstrap mounts /proc and /sys (and in some containers binds /dev) inside the root file
# system: unmount whatever is still mounted there before removing it, and never cross into a mount.
remove_work() {
  while read -r m; do umount -l "$m" 2>/dev/null || true; done \
    < <(awk -v w="$(realpath -m "$WORK")/" 'index($2, w) == 1 {print $2}' /proc/mounts | sort -r)
  rm -rf --one-file-system "$WORK" "$WORK.log"
}
remove_work
mkdir -p "$(dirname "$WORK")"
trap remove_work EXIT
debootstrap --variant=minbase bookworm "$WORK" "$MIRROR" > "$WORK.log" 2>&1 \
  || { tail -20 "$WORK.log"; echo "debootstrap failed (its log's end is above)" >&2; exit 1; }

# What later `apt-get install`s in the image should also leave out: docs (but copyright), man
# pages, info, locales; no package lists in other languages, no recommends, no kept .debs.
cat > "$WORK/etc/dpkg/dpkg.cfg.d/01-minbase-prune" <<'CFG'
path-exclude /usr/share/doc/*
path-include /usr/share/doc/*/copyright
path-exclude /usr/share/man/*
path-exclude /usr/share/info/*
path-exclude /usr/share/locale/*
path-exclude /usr/share/lintian/*
CFG
cat > "$WORK/etc/apt/apt.conf.d/01-minbase" <<'CFG'
APT::Install-Recommends "false";
APT::Install-Suggests "false";
Acquire::Languages "none";
DPkg::Post-Invoke { "rm -f /var/cache/apt/archives/*.deb /var/cache/apt/*.bin || true"; };
CFG
# The security and point-release updates too, so that an image built later gets them.
cat > "$WORK/etc/apt/sources.list" <<CFG
deb $MIRROR bookworm main
deb $MIRROR bookworm-updates main
deb http://deb.debian.org/debian-security bookworm-security main
CFG

# Prune what debootstrap left: package lists and caches, logs, docs, man pages, locales.
rm -rf "$WORK"/var/lib/apt/lists/* "$WORK"/var/cache/apt/* "$WORK"/var/cache/debconf/*-old \
       "$WORK"/var/log/* "$WORK"/usr/share/man/* "$WORK"/usr/share/info/* \
       "$WORK"/usr/share/locale/* "$WORK"/usr/share/lintian/* "$WORK"/tmp/* "$WORK"/root/.??* 2>/dev/null || true
find "$WORK/usr/share/doc" -mindepth 1 -not -name copyright -not -type d -delete
find "$WORK/usr/share/doc" -mindepth 1 -type d -empty -delete
# The container engine provides these at run time.
: > "$WORK/etc/hostname"
: > "$WORK/etc/resolv.conf"
rm -f "$WORK/etc/machine-id"

echo "root file system: $(du -sh --apparent-size "$WORK" | cut -f1)"
tar -C "$WORK" --numeric-owner --one-file-system -c . \
  | TMPDIR="$(dirname "$WORK")" podman import \
      --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
      --change 'CMD ["/bin/bash"]' \
      --message "debootstrap --variant=minbase bookworm, pruned (docker/base-image.sh)" \
      --quiet - "$IMAGE" > /dev/null
echo "base image $IMAGE: $(podman image inspect --format '{{.Size}}' "$IMAGE") bytes"
