# The servers behind one name; the ingress (ingress.yaml) balances over its endpoints.
# Depends on: deployment.yaml.
apiVersion: v1
kind: Service
metadata:
  name: ivie-server
  labels: {app.kubernetes.io/name: ivie-server}
spec:
  selector: {app.kubernetes.io/name: ivie-server}
  ports:
    - {name: http, port: 8080, targetPort: http, protocol: TCP}
