# Scale on CPU: each request's work runs on the workers, so CPU tracks load. 70% of the 1-CPU
# request leaves room before the queue fills (a full queue answers 503 overloaded at once).
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: splinetrack
  labels: {app.kubernetes.io/name: splinetrack}
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: splinetrack}
  minReplicas: 2
  maxReplicas: 10
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
  behavior:
    # Caches are per replica: do not drop warm replicas on a short lull.
    scaleDown:
      stabilizationWindowSeconds: 300
      policies:
        - {type: Pods, value: 1, periodSeconds: 60}
