# More servers when frames wait: the average of ivie_render_queue (sessions waiting for a render
# thread, from each pod's /metrics) above 2 per pod adds pods. A new pod takes over a share of the
# routing keys, so some sessions are lost and recreated by their clients (docs/deploy.md): scale
# up promptly, down slowly. Depends on: deployment.yaml, Prometheus scraping the pods, the
# Prometheus adapter with the rule of prometheus-adapter-rules.yaml.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: ivie-server
spec:
  scaleTargetRef: {apiVersion: apps/v1, kind: Deployment, name: ivie-server}
  minReplicas: 2
  maxReplicas: 12
  metrics:
    - type: Pods
      pods:
        metric: {name: ivie_render_queue}
        target: {type: AverageValue, averageValue: "2"}
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 60
    scaleDown:
      stabilizationWindowSeconds: 900
      policies:
        - {type: Pods, value: 1, periodSeconds: 300}
