# syntax=docker/dockerfile:1
#
# splinetrack's HTTP service. Build from the repository root:
#   docker build -f docker/Dockerfile -t splinetrack .
# or `docker compose -f docker/compose.yaml up --build`.
#
# Two stages: a Rust builder with the OpenBLAS development files (the core crate's build script links the system
# OpenBLAS, which Clarabel's SDP cones call for BLAS and LAPACK), and a slim Debian runtime with
# only the OpenBLAS runtime library, running as a non-root user.

ARG RUST_VERSION=1.95
ARG DEBIAN_RELEASE=bookworm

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

FROM debian:${DEBIAN_RELEASE}-slim AS runtime
# libopenblas0 is bookworm's runtime package (it pulls libopenblas0-pthread and libgfortran5);
# it provides libopenblas.so.0, the soname the binary links.
RUN apt-get update \
 && apt-get install -y --no-install-recommends libopenblas0 \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 splinetrack \
 && useradd --system --uid 10001 --gid 10001 --no-create-home --shell /usr/sbin/nologin splinetrack
COPY --from=builder /usr/local/bin/splinetrack /usr/local/bin/splinetrack
USER 10001:10001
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
