# docker compose -f docker/compose.yaml up --build
# Then: curl -s localhost:8080/readyz ; docs at http://localhost:8080/docs
services:
  splinetrack:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: splinetrack:latest
    ports:
      # only this machine; change to "8080:8080" to accept remote clients
      - "127.0.0.1:8080:8080"
    environment:
      SPLINETRACK_WORKERS: "2"          # default: the CPUs the container may use
      SPLINETRACK_QUEUE: "1024"
      SPLINETRACK_DEADLINE_MS: "30000"
      SPLINETRACK_CACHE_ENTRIES: "4096"
      SPLINETRACK_BODY_LIMIT: "8MiB"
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
          cpus: "2"
          memory: 1g
    healthcheck:
      test: ["CMD", "/usr/local/bin/splinetrack", "healthcheck"]
      interval: 10s
      timeout: 3s
      start_period: 5s
      retries: 3
