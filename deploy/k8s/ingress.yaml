# ingress-nginx in front of the servers, session-affine as in deploy/nginx/ivie.conf: requests of a
# session (and its create) are hashed on the routing key in its id ($ivie_route_key, defined by
# the maps of ingress-nginx-config.yaml); everything else is balanced by load (ewma).
# Depends on: ingress-nginx (the controller), service.yaml, ingress-nginx-config.yaml.
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: ivie-sessions
  annotations:
    nginx.ingress.kubernetes.io/upstream-hash-by: "$ivie_route_key"
    nginx.ingress.kubernetes.io/proxy-body-size: 1m
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "2"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "120"
    nginx.ingress.kubernetes.io/proxy-send-timeout: "30"
    nginx.ingress.kubernetes.io/proxy-next-upstream: "error non_idempotent"
    nginx.ingress.kubernetes.io/proxy-buffering: "on"
    nginx.ingress.kubernetes.io/proxy-buffers-number: "64"
    nginx.ingress.kubernetes.io/proxy-buffer-size: 16k
    nginx.ingress.kubernetes.io/limit-connections: "64"
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /api/v1/sessions
            pathType: Prefix
            backend:
              service: {name: ivie-server, port: {name: http}}
---
apiVersion: networking.k8s.io/v1
kind: Ingress
metadata:
  name: ivie-stateless
  annotations:
    nginx.ingress.kubernetes.io/load-balance: ewma
    nginx.ingress.kubernetes.io/proxy-body-size: 1m
    nginx.ingress.kubernetes.io/proxy-connect-timeout: "2"
    nginx.ingress.kubernetes.io/proxy-read-timeout: "120"
    nginx.ingress.kubernetes.io/proxy-next-upstream: "error non_idempotent"
    nginx.ingress.kubernetes.io/limit-connections: "64"
spec:
  ingressClassName: nginx
  rules:
    - http:
        paths:
          - path: /
            pathType: Prefix
            backend:
              service: {name: ivie-server, port: {name: http}}
