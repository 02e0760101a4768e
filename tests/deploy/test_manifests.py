#!/usr/bin/env python3
# The deployment files against the server they deploy: every YAML parses, every ivie-server flag
# they pass is one `ivie-server --help` lists, every port and probe is the one the server listens
# on and really answers (a real server is asked), the HPA's metric is one /metrics exports, and
# the ingress' hash variable is defined by the same maps as deploy/nginx/ivie.conf.
# Depends on: python3-yaml (Debian; exit 77 = skipped without it), ivie-server, deploy/.
"""usage: test_manifests.py IVIE_SERVER_EXE SOURCE_ROOT"""
import configparser
import json
import pathlib
import re
import shlex
import subprocess
import sys
import threading
import urllib.request

try:
    import yaml
except ImportError:
    print("SKIP: yaml is missing (apt-get install python3-yaml)")
    sys.exit(77)

SERVER, ROOT = sys.argv[1], pathlib.Path(sys.argv[2])
DEPLOY = ROOT / "deploy"
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


def flags_of(args):
    return [a.split("=")[0] for a in args if a.startswith("--")]


# What the server really has.
help_text = subprocess.run([SERVER, "--help"], capture_output=True, text=True, check=True).stdout
server_flags = set(re.findall(r"^\s+(--[a-z][a-z-]*)", help_text, re.M))
check({"--port", "--host", "--data-root", "--instance-id"} <= server_flags,
      f"ivie-server --help lists its flags: {sorted(server_flags)}")

# Every YAML parses.
docs = {}
for path in sorted(DEPLOY.rglob("*.yaml")):
    try:
        docs[path.relative_to(DEPLOY).as_posix()] = [d for d in yaml.safe_load_all(path.read_text()) if d]
    except yaml.YAMLError as e:
        check(False, f"{path}: {e}")
for name in ("compose.yaml", "k8s/deployment.yaml", "k8s/service.yaml", "k8s/ingress.yaml",
             "k8s/hpa.yaml", "k8s/kustomization.yaml", "k8s/gpu/kustomization.yaml"):
    check(name in docs, f"deploy/{name} exists and parses")

# The Dockerfile: the CI scripts, non-root, a health check on the server's port and /healthz.
dockerfile = (DEPLOY / "Dockerfile").read_text()
stages = {name: base for base, name in re.findall(r"^FROM (\S+) AS (\S+)", dockerfile, re.M)}
check({"build", "runtime", "gpu", "nginx"} <= set(stages), f"Dockerfile stages {stages}")
check(all(b.startswith("debian:12") or b in stages for b in stages.values()), "Debian 12 bases")
check("./deploy/install-deps.sh" in dockerfile and "cmake -S . -B build" in dockerfile,
      "the Dockerfile runs deploy/install-deps.sh and the CMake build")
runtime = dockerfile.split("AS runtime")[1].split("\nFROM ")[0]
entry = json.loads(re.search(r"^ENTRYPOINT (\[.*\])", runtime, re.M).group(1))
check(entry[0].endswith("ivie-server"), "the runtime stage runs ivie-server")
port = int(entry[entry.index("--port") + 1])
check(re.search(r"^USER (?!root)\S+", runtime, re.M) is not None, "the runtime stage is not root")
check(re.search(rf"^EXPOSE {port}$", runtime, re.M) is not None, f"EXPOSE {port}")
health = re.search(r"^HEALTHCHECK .*?CMD (\[.*\])", runtime, re.M | re.S).group(1)
check(f"/dev/tcp/127.0.0.1/{port}" in health and "/healthz" in health,
      "the HEALTHCHECK asks /healthz on the server's port")
used = {"Dockerfile": flags_of(entry)}

# compose: three servers and nginx; the server flags, the health check, the upstreams.
compose = docs["compose.yaml"][0]["services"]
servers = sorted(s for s in compose if s.startswith("ivie-"))
check(len(servers) == 3 and "nginx" in compose, f"compose: nginx + 3 servers ({sorted(compose)})")
upstreams = (DEPLOY / "nginx/upstreams.compose.conf").read_text()
for s in servers:
    svc = compose[s]
    used[f"compose {s}"] = flags_of(svc.get("command", []))
    check(str(port) in [str(p) for p in svc.get("expose", [])], f"compose {s} exposes {port}")
    check(f"/dev/tcp/127.0.0.1/{port}" in " ".join(svc["healthcheck"]["test"]),
          f"compose {s}: health check on {port}")
    check(upstreams.count(f"server {s}:{port} ") == 2, f"upstreams.compose.conf names {s}:{port}")
    check(svc["command"][svc["command"].index("--instance-id") + 1] == s,
          f"compose {s}: its instance id is its name")

# Kubernetes: the container's port, probes and Service on the server's port and /healthz.
deployment = docs["k8s/deployment.yaml"][0]
pod = deployment["spec"]["template"]
container = pod["spec"]["containers"][0]
used["k8s deployment"] = flags_of(container["args"])
ports = {p["name"]: p["containerPort"] for p in container["ports"]}
check(ports == {"http": port}, f"k8s containerPort {ports} is the server's {port}")
for probe in ("readinessProbe", "livenessProbe"):
    get = container[probe]["httpGet"]
    check(get["path"] == "/healthz" and ports.get(get["port"]) == port,
          f"k8s {probe} asks /healthz on {port}: {get}")
check("memory" in container["resources"]["requests"] and "cpu" in container["resources"]["requests"],
      "k8s resource requests")
annotations = pod["metadata"]["annotations"]
check(annotations["prometheus.io/port"] == str(port) and annotations["prometheus.io/path"] == "/metrics",
      "k8s scrape annotations name the server's port and /metrics")
service = docs["k8s/service.yaml"][0]
check(all(p["targetPort"] in ports for p in service["spec"]["ports"]), "the Service targets the container port")
check(service["spec"]["selector"] == deployment["spec"]["selector"]["matchLabels"], "the Service selects the pods")
gpu = docs["k8s/gpu/kustomization.yaml"][0]
check("nvidia.com~1gpu" in json.dumps(gpu), "the gpu overlay asks for nvidia.com/gpu")
for k in ("k8s/kustomization.yaml", "k8s/gpu/kustomization.yaml"):
    for r in docs[k][0]["resources"]:
        check((DEPLOY / pathlib.Path(k).parent / r).exists(), f"{k}: resource {r} exists")

# The ingress hashes sessions on $ivie_route_key, defined by ivie.conf's maps (the same text).
sessions_ingress = next(d for d in docs["k8s/ingress.yaml"] if d["metadata"]["name"] == "ivie-sessions")
hash_by = sessions_ingress["metadata"]["annotations"]["nginx.ingress.kubernetes.io/upstream-hash-by"]
conf = (DEPLOY / "nginx/ivie.conf").read_text()
check(hash_by == "$ivie_route_key" and "hash $ivie_route_key consistent" in upstreams,
      "ingress and compose upstreams hash on $ivie_route_key")
norm = lambda s: re.sub(r"\s+", " ", s).strip()  # noqa: E731
conf_maps = norm("\n".join(re.findall(r"^map .*?^\}", conf, re.S | re.M)))
controller = next(d for d in docs["k8s/ingress-nginx-config.yaml"] if d["metadata"]["name"] == "ingress-nginx-controller")
check(norm(controller["data"]["http-snippet"]) == conf_maps,
      "ingress-nginx's http-snippet holds exactly deploy/nginx/ivie.conf's maps")
check("map $uri $ivie_route_key" in conf_maps, "the maps define $ivie_route_key")
headers = next(d for d in docs["k8s/ingress-nginx-config.yaml"] if d["metadata"]["name"] == "ivie-proxy-headers")
check(headers["data"] == {"X-Ivie-Session-Key": "$ivie_create_key"} and
      "proxy_set_header X-Ivie-Session-Key $ivie_create_key" in conf,
      "the create's routing key reaches the server as X-Ivie-Session-Key (ingress and nginx)")

# The HPA scales on a metric the server exports, through the adapter rule that names it.
hpa = docs["k8s/hpa.yaml"][0]
metric = hpa["spec"]["metrics"][0]["pods"]["metric"]["name"]
rules = yaml.safe_load(docs["k8s/prometheus-adapter-rules.yaml"][0]["data"]["config.yaml"])
check(any(metric in r["seriesQuery"] for r in rules["rules"]), f"an adapter rule serves {metric}")
check(hpa["spec"]["scaleTargetRef"]["name"] == deployment["metadata"]["name"], "the HPA scales the Deployment")

# systemd: a non-root unit that runs ivie-server.
unit = configparser.ConfigParser(interpolation=None, strict=False)
unit.optionxform = str
unit.read(DEPLOY / "systemd/ivie-server.service")
exec_start = shlex.split(unit["Service"]["ExecStart"])
check(exec_start[0].endswith("/ivie-server"), "the unit runs ivie-server")
check(unit["Service"].get("User", "root") != "root", "the unit is not root")
check("WantedBy" in unit["Install"], "the unit can be enabled")
used["systemd"] = flags_of(exec_start)

# cluster.sh's server command line.
cluster = (DEPLOY / "cluster.sh").read_text()
line = next(l for l in cluster.splitlines() if l.strip().startswith('"$server"'))
used["cluster.sh"] = flags_of(shlex.split(line.replace("\\", "")))

# Replicas behind a balancer say so: an unknown session of another replica is session_lost there
# (the image and the unit may run alone: they do not).
for where, flags in used.items():
    if where.startswith(("compose ", "k8s ", "cluster.sh")):
        check("--behind-balancer" in flags, f"{where} runs behind a balancer: --behind-balancer")

for where, flags in used.items():
    for f in flags:
        check(f in server_flags, f"{where} passes {f}, which ivie-server --help does not list")

# A real server answers the probes' path and exports the HPA's metric.
server = subprocess.Popen([SERVER, "--port", "0", "--quiet"], stderr=subprocess.PIPE, text=True)
try:
    base = None
    for line in server.stderr:
        if m := re.search(r"listening on (http://[^/]+)/", line):
            base = m.group(1)
            break
    check(base is not None, "the server starts")
    threading.Thread(target=server.stderr.read, daemon=True).start()
    if base:
        with urllib.request.urlopen(base + "/healthz", timeout=60) as r:
            check(r.status == 200 and json.loads(r.read())["status"] == "ok", "/healthz answers 200")
        with urllib.request.urlopen(base + "/metrics", timeout=60) as r:
            text = r.read().decode()
            check(re.search(rf"^{metric}\b", text, re.M) is not None, f"/metrics exports {metric}")
finally:
    server.terminate()
    server.wait(timeout=30)

print(f"{len(failures)} failed" if failures else "deploy manifests: all checks passed")
sys.exit(1 if failures else 0)
