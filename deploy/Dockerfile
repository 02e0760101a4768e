# IVIE in containers (Debian 12), built from the repository root:
#   docker build -f deploy/Dockerfile -t ivie .                  the server (Mesa llvmpipe / EGL)
#   docker build -f deploy/Dockerfile --target gpu -t ivie:gpu .  NVIDIA container runtime (EGL device)
#   docker build -f deploy/Dockerfile --target nginx -t ivie-nginx .   the balancer of compose.yaml
# The build stage runs the same scripts as CI (deploy/install-deps.sh, then CMake); the runtime
# stages hold only the programs, the web client and the shared libraries they link.
# Depends on: deploy/install-deps.sh, deploy/nginx/*, Debian's archive.

FROM debian:12 AS build
WORKDIR /src
COPY . .
# IVIE_DEPS=build: the build's packages, not the browser tests' (chromium, node).
RUN IVIE_DEPS=build ./deploy/install-deps.sh
RUN cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DIVIE_BUILD_TESTS=OFF -DIVIE_BUILD_BENCH=OFF \
 && cmake --build build -j"$(nproc)" --target ivie-server ivie-render ivie-filter ivie-load ivie-convert
# The programs and their web client in /opt/ivie; the Debian packages of the libraries they link.
RUN mkdir -p /opt/ivie/bin /opt/ivie/share/ivie \
 && cp build/server/ivie-server build/tools/ivie-render build/tools/ivie-filter build/tools/ivie-load \
       build/tools/ivie-convert /opt/ivie/bin/ \
 && cp -r web_client /opt/ivie/share/ivie/web_client \
 && ldd /opt/ivie/bin/* | awk '/=> \//{print $3}' | sort -u | xargs -r dpkg -S 2>/dev/null \
    | cut -d: -f1 | sort -u >/opt/ivie/runtime-packages.txt

FROM debian:12-slim AS runtime
COPY --from=build /opt/ivie/runtime-packages.txt /tmp/
# libgl1-mesa-dri and libegl-mesa0 are loaded at run time (not seen by ldd): llvmpipe and EGL.
RUN apt-get update -qq \
 && apt-get install -y -qq --no-install-recommends $(cat /tmp/runtime-packages.txt) \
    libgl1-mesa-dri libegl-mesa0 libegl1 \
 && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt \
 && useradd --system --uid 10001 --home-dir /var/cache/ivie --create-home ivie \
 && mkdir -p /data && chown ivie /data
COPY --from=build /opt/ivie /opt/ivie
USER ivie
ENV XDG_CACHE_HOME=/var/cache/ivie
VOLUME /data
EXPOSE 8080
# /healthz with bash alone (no curl in the slim image): 200 when the server can render.
HEALTHCHECK --interval=15s --timeout=5s --start-period=30s --retries=3 \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && head -n 1 <&3 | grep -q ' 200 '"]
ENTRYPOINT ["/opt/ivie/bin/ivie-server", "--host", "0.0.0.0", "--port", "8080", "--data-root", "/data"]

# The NVIDIA container runtime mounts the driver's EGL library and its glvnd vendor file when
# "graphics" is among the capabilities; the server's EGL device context then finds the GPU.
FROM runtime AS gpu
ENV NVIDIA_VISIBLE_DEVICES=all \
    NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility

# The balancer of deploy/compose.yaml: Debian's nginx with deploy/nginx/ivie.conf, as a user.
FROM debian:12-slim AS nginx
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends nginx \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /tmp/nginx && chown www-data /tmp/nginx
COPY deploy/nginx/container.conf /etc/nginx/nginx.conf
COPY deploy/nginx/ivie.conf deploy/nginx/upstreams.compose.conf /etc/nginx/ivie/
USER www-data
EXPOSE 8080
HEALTHCHECK --interval=15s --timeout=5s --retries=3 \
  CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/8080 && printf 'GET /healthz HTTP/1.0\\r\\n\\r\\n' >&3 && head -n 1 <&3 | grep -q ' 200 '"]
ENTRYPOINT ["nginx", "-g", "daemon off;"]
