# ivie-server pods (docs/deploy.md "Kubernetes"): the image of deploy/Dockerfile, probes on the
# server's real /healthz and port, resource requests sized for --memory-budget 2G, scraped by
# Prometheus for the HorizontalPodAutoscaler (hpa.yaml). GPU nodes: kustomize overlay gpu/.
# Depends on: deploy/Dockerfile, a PersistentVolumeClaim "ivie-data" holding the volumes.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: ivie-server
  labels: {app.kubernetes.io/name: ivie-server}
spec:
  replicas: 3
  selector:
    matchLabels: {app.kubernetes.io/name: ivie-server}
  template:
    metadata:
      labels: {app.kubernetes.io/name: ivie-server}
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/port: "8080"
        prometheus.io/path: /metrics
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        fsGroup: 10001
      # SIGTERM: the server stops accepting and finishes the frames in flight.
      terminationGracePeriodSeconds: 30
      containers:
        - name: ivie-server
          image: ivie:latest
          # The image's entrypoint is ivie-server --host 0.0.0.0 --port 8080 --data-root /data.
          # --no-auth: replicas behind the ingress must share a credential, or each would make its
          # own token (docs/security.md); for a reachable cluster mount one Secret as --token-file.
          args: ["--instance-id", "$(POD_NAME)", "--behind-balancer", "--memory-budget", "2G",
                 "--upload-quota", "0", "--no-auth"]
          env:
            - name: POD_NAME
              valueFrom: {fieldRef: {fieldPath: metadata.name}}
          ports:
            - {name: http, containerPort: 8080, protocol: TCP}
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            initialDelaySeconds: 20
            periodSeconds: 15
            timeoutSeconds: 5
            failureThreshold: 4
          # llvmpipe renders on the CPU: two cores render a 512x512 frame of a 256^3 volume in
          # ~30 ms (docs/bench/server.txt); memory: the 2G budget plus the process itself.
          resources:
            requests: {cpu: "2", memory: 3Gi}
            limits: {memory: 4Gi}
          volumeMounts:
            - {name: data, mountPath: /data, readOnly: true}
            - {name: cache, mountPath: /var/cache/ivie}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: ivie-data, readOnly: true}
        - name: cache
          emptyDir: {}
