# nginx and three ivie-servers (docs/deploy.md): docker compose -f deploy/compose.yaml up --build
# then http://localhost:8080/. Volumes come from ../../shared/data (IVIE_DATA overrides), read-only
# except uploads. Depends on: deploy/Dockerfile (targets runtime and nginx).
x-ivie-server: &ivie-server
  build: {context: .., dockerfile: deploy/Dockerfile, target: runtime}
  image: ivie:latest
  volumes:
    - ${IVIE_DATA:-../../shared/data}:/data:ro
  expose: ["8080"]
  restart: unless-stopped
  stop_signal: SIGTERM
  stop_grace_period: 30s
  healthcheck:
    test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && head -n 1 <&3 | grep -q ' 200 '"]
    interval: 15s
    timeout: 5s
    start_period: 30s

# --no-auth: the three replicas sit behind nginx and must accept the same credential; without it
# each would make its own token (docs/security.md). For a reachable deployment give them one
# shared --token-file instead (a compose secret) and keep nginx's TLS listener in front.
services:
  ivie-1:
    <<: *ivie-server
    command: ["--instance-id", "ivie-1", "--behind-balancer", "--upload-quota", "0", "--no-auth"]
  ivie-2:
    <<: *ivie-server
    command: ["--instance-id", "ivie-2", "--behind-balancer", "--upload-quota", "0", "--no-auth"]
  ivie-3:
    <<: *ivie-server
    command: ["--instance-id", "ivie-3", "--behind-balancer", "--upload-quota", "0", "--no-auth"]
  nginx:
    build: {context: .., dockerfile: deploy/Dockerfile, target: nginx}
    image: ivie-nginx:latest
    ports: ["8080:8080"]
    depends_on:
      ivie-1: {condition: service_healthy}
      ivie-2: {condition: service_healthy}
      ivie-3: {condition: service_healthy}
    restart: unless-stopped
