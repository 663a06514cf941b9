# The store the replicas share (docs/deployment.md "Running several replicas"): one Redis, no persistence
# (every value is a cache entry that a replica can compute again, with a TTL), memory capped with
# eviction of the least recently used keys. To use a managed Redis instead, delete this file's
# objects and point SPLINETRACK_STORE_URL in deployment.yaml at it (rediss:// for TLS).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: splinetrack-redis
  labels: {app.kubernetes.io/name: splinetrack-redis, app.kubernetes.io/part-of: splinetrack}
spec:
  replicas: 1
  selector:
    matchLabels: {app.kubernetes.io/name: splinetrack-redis}
  template:
    metadata:
      labels: {app.kubernetes.io/name: splinetrack-redis, app.kubernetes.io/part-of: splinetrack}
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 999
        runAsGroup: 999
        seccompProfile: {type: RuntimeDefault}
      containers:
        - name: redis
          image: redis:7.4
          imagePullPolicy: IfNotPresent
          args: ["--save", "", "--appendonly", "no", "--maxmemory", "400mb", "--maxmemory-policy", "allkeys-lru"]
          ports:
            - {name: redis, containerPort: 6379, protocol: TCP}
          resources:
            requests: {cpu: 100m, memory: 128Mi}
            limits: {cpu: "1", memory: 512Mi}
          securityContext:
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            privileged: false
            capabilities: {drop: [ALL]}
          readinessProbe:
            exec: {command: ["redis-cli", "ping"]}
            periodSeconds: 5
            timeoutSeconds: 2
          livenessProbe:
            tcpSocket: {port: redis}
            periodSeconds: 10
            timeoutSeconds: 3
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - {name: data, emptyDir: {}}
---
apiVersion: v1
kind: Service
metadata:
  name: splinetrack-redis
  labels: {app.kubernetes.io/name: splinetrack-redis, app.kubernetes.io/part-of: splinetrack}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: splinetrack-redis}
  ports:
    - {name: redis, port: 6379, targetPort: redis, protocol: TCP}
