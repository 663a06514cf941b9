# splinetrack's HTTP service on Kubernetes: an example, validated offline against the Kubernetes
# JSON schemas by docker/smoke.sh (kubernetes-validate, strict). Apply with
#   kubectl apply -f deploy/kubernetes/
# The image is docker/Dockerfile's (either target); push it where the cluster can pull it.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: splinetrack
  labels: {app.kubernetes.io/name: splinetrack}
spec:
  replicas: 2
  selector:
    matchLabels: {app.kubernetes.io/name: splinetrack}
  strategy:
    type: RollingUpdate
    rollingUpdate: {maxUnavailable: 0, maxSurge: 1}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splinetrack}
    spec:
      # On delete, Kubernetes removes the pod from the Service's endpoints and sends SIGTERM at
      # the same time. The service then keeps serving for SPLINETRACK_DRAIN_MS (5 s, while
      # /readyz answers 503, so that every kube-proxy and load balancer has stopped sending it
      # new requests), stops accepting, and gives in-flight requests SPLINETRACK_GRACE_MS (10 s)
      # to finish: it exits within 15 s. 20 s leaves 5 s before the SIGKILL.
      terminationGracePeriodSeconds: 20
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: splinetrack
          image: registry.example.com/splinetrack:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          ports:
            - {name: http, containerPort: 8080, protocol: TCP}
          env:
            - {name: SPLINETRACK_ADDR, value: "0.0.0.0:8080"}
            # as many workers as the CPU limit: one solve per worker, each on one core
            # (the built-in BLAS/LAPACK routines start no threads of their own)
            - {name: SPLINETRACK_WORKERS, value: "2"}
            - {name: SPLINETRACK_QUEUE, value: "1024"}
            - {name: SPLINETRACK_DEADLINE_MS, value: "30000"}
            - {name: SPLINETRACK_CACHE_ENTRIES, value: "4096"}
            - {name: SPLINETRACK_BODY_LIMIT, value: "8MiB"}
            - {name: SPLINETRACK_BODY_BUDGET, value: "256MiB"}
            - {name: SPLINETRACK_MAX_RESPONSE, value: "16MiB"}
            - {name: SPLINETRACK_DRAIN_MS, value: "5000"}
            - {name: SPLINETRACK_GRACE_MS, value: "10000"}
            - {name: SPLINETRACK_LOG_FORMAT, value: "json"}
            # the store the replicas share (redis.yaml; docs/deployment.md "Running several replicas"), and
            # the key that seals its values, from a Secret made with
            #   kubectl create secret generic splinetrack-store --from-literal=secret=$(openssl rand -hex 32)
            # (optional: without it values are sealed with a plain hash)
            - {name: SPLINETRACK_STORE_URL, value: "redis://splinetrack-redis:6379/0"}
            - name: SPLINETRACK_STORE_SECRET
              valueFrom:
                secretKeyRef: {name: splinetrack-store, key: secret, optional: true}
            - {name: RUST_LOG, value: "info"}
          resources:
            # requests: the steady state (2 workers busy: up to 2 cores; the three caches full at
            # 4096 entries measured about 110 MB resident, docs/performance.md "Load test").
            # limits: 2 CPUs for the 2 workers; memory as in docker/compose.yaml, where the
            # budget behind 1 GiB is spelled out.
            requests: {cpu: "1", memory: 256Mi}
            limits: {cpu: "2", memory: 1Gi}
          securityContext:
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            privileged: false
            capabilities: {drop: [ALL]}
          # Ready: /readyz is 200 until SIGTERM, then 503 through the drain. The service starts
          # in well under a second (docker/smoke.sh measures it), so no startup probe.
          readinessProbe:
            httpGet: {path: /readyz, port: http}
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 1
            successThreshold: 1
          # Alive: /healthz stays 200 while draining (and answers "degraded" with a 200 when
          # every worker has been busy for a second: busy is not dead). It is served from the
          # reserve connections even when every other connection has a request in flight.
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
