# syntax=docker/dockerfile:1
#
# splinetrack's HTTP service. Two ways to build it, both from this one file:
#
# 1. On a machine that can pull from a registry (the default target, `runtime`), from the
#    repository root:
#      docker build -f docker/Dockerfile -t splinetrack .
#    or `docker compose -f docker/compose.yaml up --build`. A Rust builder stage with the OpenBLAS
#    development files compiles the binary (the core crate's build script links the system
#    OpenBLAS, which Clarabel's SDP cones call for BLAS and LAPACK).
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
# Both runtime images run as the non-root user 10001 with only the OpenBLAS runtime library.

ARG RUST_VERSION=1.95
ARG DEBIAN_RELEASE=bookworm
# Any bookworm with apt works: debian:bookworm-slim from a registry, or a local minbase.
ARG RUNTIME_BASE=debian:${DEBIAN_RELEASE}-slim

FROM rust:${RUST_VERSION}-slim-${DEBIAN_RELEASE} AS builder
RUN apt-get update \
 && apt-get install -y --no-install-recommends libopenblas-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
# BuildKit cache mounts keep the registry and the target directory between builds, so a source
# change recompiles the crate, not its dependencies. The binary is copied out of the cached target.
RUN --mount=type=cache,target=/usr/local/cargo/registry \
    --mount=type=cache,target=/src/target \
    cargo build --release --locked --bin splinetrack \
 && objcopy --strip-debug target/release/splinetrack /usr/local/bin/splinetrack

# What both runtime images share: everything but the binary.
FROM ${RUNTIME_BASE} AS runtime-base
# libopenblas0 is bookworm's runtime package (it pulls libopenblas0-pthread and libgfortran5);
# it provides libopenblas.so.0, the soname the binary links. Then apt's lists and caches, and
# the docs (but their copyright files), man pages and locales go: the image only runs the binary.
RUN export DEBIAN_FRONTEND=noninteractive \
 && apt-get update \
 && apt-get install -y --no-install-recommends libopenblas0 \
 && apt-get clean \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/cache/debconf/*-old /var/log/apt \
           /var/log/dpkg.log /usr/share/man/* /usr/share/info/* /usr/share/locale/* \
 && find /usr/share/doc -mindepth 1 -not -name copyright -not -type d -delete \
 && groupadd --system --gid 10001 splinetrack \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --shell /usr/sbin/nologin splinetrack
# Listen on every interface inside the container; publish the port to choose who can reach it.
# OpenBLAS must not start its own threads per call: the service already runs one solve per worker,
# and the variable is read when the library loads, so it is set here rather than by the program.
ENV SPLINETRACK_ADDR=0.0.0.0:8080 \
    SPLINETRACK_LOG_FORMAT=json \
    RUST_LOG=info \
    OPENBLAS_NUM_THREADS=1
EXPOSE 8080
# The image has no curl or wget: the binary probes itself (one HTTP GET of /readyz over TCP,
# exit 0 on 2xx). It reads SPLINETRACK_ADDR like `serve` does, and probes 0.0.0.0 on 127.0.0.1.
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD ["/usr/local/bin/splinetrack", "healthcheck"]
# SIGTERM: /readyz turns 503, in-flight requests get SPLINETRACK_GRACE_MS to finish, then exit.
STOPSIGNAL SIGTERM
ENTRYPOINT ["/usr/local/bin/splinetrack"]
CMD ["serve"]

# The binary from the build context (see 2. above).
FROM runtime-base AS runtime-prebuilt
COPY splinetrack /usr/local/bin/splinetrack
USER 10001:10001

# The default target (the last stage): the binary from the builder stage.
FROM runtime-base AS runtime
COPY --from=builder /usr/local/bin/splinetrack /usr/local/bin/splinetrack
USER 10001:10001
