# Two replicas of splinetrack on one Redis, behind one port (an nginx in front):
#   docker compose -f docker/compose.yaml up --build
# Then: curl -s localhost:8080/readyz ; docs at http://localhost:8080/docs
# Without a registry, build localhost/splinetrack:latest first (docker/Dockerfile, target
# runtime-prebuilt; docker/smoke.sh does), then `podman-compose -f docker/compose.yaml up -d --no-build`.
# SPLINETRACK_PORT chooses the host port (default 8080); SPLINETRACK_REDIS_IMAGE and
# SPLINETRACK_PROXY_IMAGE other images of Redis and nginx (docker/smoke.sh, which has no registry,
# builds one from Debian's packages).

# What both replicas share.
x-splinetrack: &splinetrack
    image: splinetrack:latest
    depends_on: [redis]
    environment:
      SPLINETRACK_WORKERS: "2"          # default: the CPUs the container may use
      SPLINETRACK_QUEUE: "1024"
      SPLINETRACK_DEADLINE_MS: "30000"
      SPLINETRACK_CACHE_ENTRIES: "4096"
      SPLINETRACK_BODY_LIMIT: "8MiB"
      SPLINETRACK_BODY_BUDGET: "256MiB"
      SPLINETRACK_MAX_RESPONSE: "16MiB"
      SPLINETRACK_LOG_FORMAT: "json"
      # the store the replicas share (docs/deployment.md "Running several replicas"); set
      # SPLINETRACK_STORE_SECRET here too (the same on both) when others can write to the Redis
      SPLINETRACK_STORE_URL: "redis://redis:6379/0"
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
          # estimate from the limits, not a measured peak; docs/api.md "Limits and timeouts"):
          #   bodies and grids being read, --body-budget          256 MiB
          #   their parsed documents, at most about as much again ~256 MiB
          #   the three caches full at --cache-entries 4096       ~110 MB (measured, docs/performance.md "Load test")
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

services:
  splinetrack-1:
    <<: *splinetrack
    build:
      context: ..
      dockerfile: docker/Dockerfile
  splinetrack-2:
    <<: *splinetrack
    depends_on: [redis, splinetrack-1] # the image splinetrack-1 builds

  # The shared store: cache entries only, so no persistence, and memory capped with eviction of
  # the least recently used keys.
  redis:
    image: ${SPLINETRACK_REDIS_IMAGE:-redis:7.4}
    command: ["redis-server", "--save", "", "--appendonly", "no", "--protected-mode", "no",
              "--maxmemory", "400mb", "--maxmemory-policy", "allkeys-lru"]
    restart: unless-stopped
    read_only: true
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 2s
      retries: 3

  # One port for both replicas: round robin, the next replica on a connection error.
  front:
    image: ${SPLINETRACK_PROXY_IMAGE:-nginx:1.27}
    command: ["nginx", "-e", "stderr", "-c", "/etc/splinetrack/nginx.conf", "-g", "daemon off;"]
    volumes:
      - ./nginx.conf:/etc/splinetrack/nginx.conf:ro
    tmpfs: [/tmp]
    read_only: true
    ports:
      # only this machine; change to "8080:8080" to accept remote clients
      - "127.0.0.1:${SPLINETRACK_PORT:-8080}:8080"
    depends_on: [splinetrack-1, splinetrack-2]
    restart: unless-stopped
