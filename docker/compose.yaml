# docker compose -f docker/compose.yaml up --build
# Then: curl -s localhost:8080/readyz ; docs at http://localhost:8080/docs
# Without a registry, build localhost/splinetrack:latest first (docker/Dockerfile, target
# runtime-prebuilt; docker/smoke.sh does), then `podman-compose -f docker/compose.yaml up -d --no-build`.
# SPLINETRACK_PORT chooses the host port (default 8080).
services:
  splinetrack:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: splinetrack:latest
    ports:
      # only this machine; change to "8080:8080" to accept remote clients
      - "127.0.0.1:${SPLINETRACK_PORT:-8080}:8080"
    environment:
      SPLINETRACK_WORKERS: "2"          # default: the CPUs the container may use
      SPLINETRACK_QUEUE: "1024"
      SPLINETRACK_DEADLINE_MS: "30000"
      SPLINETRACK_CACHE_ENTRIES: "4096"
      SPLINETRACK_BODY_LIMIT: "8MiB"
      SPLINETRACK_BODY_BUDGET: "256MiB"
      SPLINETRACK_MAX_RESPONSE: "16MiB"
      SPLINETRACK_LOG_FORMAT: "json"
      # on stop: 2 s not-ready while still serving (load balancers notice), then 10 s for
      # in-flight requests; both within stop_grace_period below
      SPLINETRACK_DRAIN_MS: "2000"
      SPLINETRACK_GRACE_MS: "10000"
      RUST_LOG: "info"
    stop_signal: SIGTERM
    stop_grace_period: 15s
    restart: unless-stopped
    read_only: true
    cap_drop: [ALL]
    security_opt:
      - "no-new-privileges:true"
    deploy:
      resources:
        limits:
          cpus: "2"                     # = SPLINETRACK_WORKERS: one solve per worker
          # 1 GiB covers what the service's own limits let it hold, with room to spare (an
          # estimate from the limits, not a measured peak; README "Limits and timeouts"):
          #   request bodies held at once, --body-budget          256 MiB
          #   their parsed documents, at most about as much again ~256 MiB
          #   the three caches full at --cache-entries 4096       ~110 MB (measured, README "Load test")
          #   responses being built: 2 workers x --max-response   2 x 16 MiB, twice over while serialized
          #   binary, thread stacks                               ~30 MB
          # about 710 MiB (docker/smoke.sh adds it up from this file); the rest is for responses
          # still waiting on slow readers (each one freed after --write-timeout-ms without
          # progress) and allocator slack. Raise it with
          # SPLINETRACK_BODY_BUDGET or SPLINETRACK_CACHE_ENTRIES; the container's idle resident
          # set is about 7 MB after a scenario and a plan (docker/smoke.sh prints it).
          memory: 1g
    healthcheck:
      test: ["CMD", "/usr/local/bin/splinetrack", "healthcheck"]
      interval: 10s
      timeout: 3s
      start_period: 5s
      retries: 3
