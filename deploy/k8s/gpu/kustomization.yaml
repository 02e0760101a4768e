# ivie-server on NVIDIA nodes: the gpu image (deploy/Dockerfile --target gpu), one GPU a pod
# (the NVIDIA device plugin), the EGL device renderer instead of llvmpipe.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ..
images:
  - {name: "ivie:latest", newName: ivie, newTag: gpu}
patches:
  - target: {kind: Deployment, name: ivie-server}
    patch: |
      - op: add
        path: /spec/template/spec/containers/0/resources/limits/nvidia.com~1gpu
        value: 1
      - op: replace
        path: /spec/template/spec/containers/0/resources/requests/cpu
        value: "1"
