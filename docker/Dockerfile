# syntax=docker/dockerfile:1
#
# splinetrack's HTTP service. Two ways to build it, both from this one file:
#
# 1. On a machine that can pull from a registry (the default target, `runtime`), from the
#    repository root:
#      docker build -f docker/Dockerfile -t splinetrack .
#    or `docker compose -f docker/compose.yaml up --build`. A Rust builder stage compiles the binary
#    (nothing but the Rust toolchain: Clarabel's BLAS/LAPACK calls are built in, crates/
#    splinetrack-lapack).
#
# 2. From a binary built on the host (`--target runtime-prebuilt`), for machines with no registry:
#    the context is a directory that holds only the binary, named `splinetrack` (the repository
#    root cannot be the context here: .dockerignore leaves target/ out of it, and sending a
#    many-GB target/ to the builder would be slow anyway). The base is then a local image, e.g.
#    the debootstrap'd bookworm minbase that docker/base-image.sh imports:
#      mkdir -p target/container/context
#      objcopy --strip-debug target/release/splinetrack target/container/context/splinetrack
#      podman build --format docker --network host -f docker/Dockerfile --target runtime-prebuilt \
#        --build-arg RUNTIME_BASE=localhost/debian:bookworm-minbase \
#        -t localhost/splinetrack:latest target/container/context
#    docker/smoke.sh does exactly this. (`--format docker`: podman's default OCI format has no
#    HEALTHCHECK. The binary must be built on bookworm or older: it links the host's glibc.)
#
# Both runtime images are distroless-like: `FROM scratch` with the binary, the glibc libraries `ldd`
# names for it, the CA certificates, a user and group 10001 in /etc/passwd and /etc/group, an empty
# /tmp, and three small tools with their own libraries (`sh`, `id`, `touch`: what docker/smoke.sh
# runs in the container to show the user and the read-only root). No package manager, no shell
# profile, no other library. They run as the non-root user 10001.

ARG RUST_VERSION=1.95
ARG DEBIAN_RELEASE=bookworm
# Any bookworm with apt works: debian:bookworm-slim from a registry, or a local minbase.
ARG RUNTIME_BASE=debian:${DEBIAN_RELEASE}-slim

FROM rust:${RUST_VERSION}-slim-${DEBIAN_RELEASE} AS builder
WORKDIR /src
COPY . .
# BuildKit cache mounts keep the registry and the target directory between builds, so a source
# change recompiles the crate, not its dependencies. The binary is copied out of the cached target.
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin splinetrack \
 && objcopy --strip-debug target/release/splinetrack /usr/local/bin/splinetrack

# The root file system of both runtime images, assembled under /rootfs on a Debian base: the
# merged-/usr links (/bin, /lib, /lib64, /sbin into /usr, as bookworm has them), the CA bundle, the
# user, /tmp, and the tools. `with-libs FILE...` copies each file and every library `ldd` names for
# it to the path the dynamic loader resolves (no ld.so.cache: the loader's default directories are
# /lib/x86_64-linux-gnu and the like, reached through those links).
FROM ${RUNTIME_BASE} AS rootfs-base
RUN export DEBIAN_FRONTEND=noninteractive \
 && apt-get update \
 && apt-get install -y --no-install-recommends ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && printf '%s\n' '#!/bin/sh' 'set -eu' 'for f in "$@"; do' \
      '  for p in "$f" $(ldd "$f" | grep -o "/[^ ]*"); do' \
      '    [ "${p#/rootfs/}" = "$p" ] || continue' \
      '    d=/rootfs$(realpath "$(dirname "$p")")' \
      '    mkdir -p "$d" && cp -L "$p" "$d/$(basename "$p")"' \
      '  done' 'done' > /usr/local/sbin/with-libs \
 && chmod 755 /usr/local/sbin/with-libs \
 && mkdir -p /rootfs/usr/bin /rootfs/usr/lib /rootfs/usr/lib64 /rootfs/usr/sbin /rootfs/usr/local/bin \
      /rootfs/etc/ssl/certs /rootfs/tmp \
 && ln -s usr/bin /rootfs/bin && ln -s usr/lib /rootfs/lib && ln -s usr/lib64 /rootfs/lib64 \
 && ln -s usr/sbin /rootfs/sbin \
 && chmod 1777 /rootfs/tmp \
 && cp /etc/ssl/certs/ca-certificates.crt /rootfs/etc/ssl/certs/ \
 && printf 'root:x:0:0:root:/root:/usr/sbin/nologin\nsplinetrack:x:10001:10001::/nonexistent:/usr/sbin/nologin\n' \
      > /rootfs/etc/passwd \
 && printf 'root:x:0:\nsplinetrack:x:10001:\n' > /rootfs/etc/group \
 && with-libs /bin/sh /usr/bin/id /usr/bin/touch

# ... with the binary from the build context (see 2. above) or from the builder stage.
FROM rootfs-base AS rootfs-prebuilt
COPY splinetrack /rootfs/usr/local/bin/splinetrack
RUN with-libs /rootfs/usr/local/bin/splinetrack

FROM rootfs-base AS rootfs-built
COPY --from=builder /usr/local/bin/splinetrack /rootfs/usr/local/bin/splinetrack
RUN with-libs /rootfs/usr/local/bin/splinetrack

# What both runtime images share: everything but the files.
FROM scratch AS runtime-config
# Listen on every interface inside the container; publish the port to choose who can reach it.
ENV PATH=/usr/local/bin:/usr/bin \
    SPLINETRACK_ADDR=0.0.0.0:8080 \
    SPLINETRACK_LOG_FORMAT=json \
    RUST_LOG=info
EXPOSE 8080
# The image has no curl or wget: the binary probes itself (one HTTP GET of /readyz over TCP,
# exit 0 on 2xx). It reads SPLINETRACK_ADDR like `serve` does, and probes 0.0.0.0 on 127.0.0.1.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/splinetrack", "healthcheck"]
# SIGTERM: /readyz turns 503, in-flight requests get SPLINETRACK_GRACE_MS to finish, then exit.
STOPSIGNAL SIGTERM
USER 10001:10001
ENTRYPOINT ["/usr/local/bin/splinetrack"]
CMD ["serve"]

# The binary from the build context (see 2. above).
FROM runtime-config AS runtime-prebuilt
COPY --from=rootfs-prebuilt /rootfs /

# The default target (the last stage): the binary from the builder stage.
FROM runtime-config AS runtime
COPY --from=rootfs-built /rootfs /
