# The Prometheus adapter's rule that exposes ivie_render_queue as a per-pod custom metric for
# hpa.yaml (merge into the adapter's rules). Depends on: prometheus-adapter, Prometheus.
apiVersion: v1
kind: ConfigMap
metadata:
  name: prometheus-adapter-ivie-rules
  namespace: monitoring
data:
  config.yaml: |
    rules:
      - seriesQuery: 'ivie_render_queue{namespace!="",pod!=""}'
        resources:
          overrides:
            namespace: {resource: namespace}
            pod: {resource: pod}
        name: {matches: "ivie_render_queue", as: "ivie_render_queue"}
        metricsQuery: 'avg_over_time(ivie_render_queue{<<.LabelMatchers>>}[1m])'
