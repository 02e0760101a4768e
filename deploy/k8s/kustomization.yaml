# kubectl apply -k deploy/k8s (CPU rendering); deploy/k8s/gpu for NVIDIA nodes.
# ingress-nginx-config.yaml and prometheus-adapter-rules.yaml belong to those controllers' own
# namespaces and are applied (merged) separately.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - deployment.yaml
  - service.yaml
  - ingress.yaml
  - hpa.yaml
