apiVersion: v1
kind: Service
metadata:
  name: splinetrack
  labels: {app.kubernetes.io/name: splinetrack}
spec:
  type: ClusterIP
  selector: {app.kubernetes.io/name: splinetrack}
  ports:
    - {name: http, port: 80, targetPort: http, protocol: TCP}
