#!/usr/bin/env python3
# protocol/openapi.yaml against the code, a real ivie-server and the documents: every route the
# server registers and answers is in it (and nothing else is), the server's answers validate
# against its schemas, the scene examples of CONTRACT.md, docs and tools validate and are accepted
# by the server, and the schema rejects what the server rejects.
# Depends on: python3-yaml, python3-jsonschema (Debian; exit 77 = skipped without them), ivie-server.
"""usage: test_openapi.py IVIE_SERVER_EXE SOURCE_ROOT"""
import json
import os
import pathlib
import re
import subprocess
import sys
import threading
import urllib.error
import urllib.request

try:
    import jsonschema
    import yaml
except ImportError as e:
    print(f"SKIP: {e.name} is missing (apt-get install python3-jsonschema python3-yaml)")
    sys.exit(77)

SERVER, ROOT = sys.argv[1], pathlib.Path(sys.argv[2])
DOC = yaml.safe_load((ROOT / "protocol/openapi.yaml").read_text())
METHODS = ("get", "post", "patch", "delete", "put")
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


def validator(name):
    """A 2020-12 validator of components.schemas[name] whose $refs resolve in the document."""
    resolver = jsonschema.RefResolver.from_schema(DOC)
    return jsonschema.Draft202012Validator({"$ref": f"#/components/schemas/{name}"},
                                           resolver=resolver)


def valid(name, instance):
    errors = sorted(validator(name).iter_errors(instance), key=str)
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in errors[:3]]


# --- The document: OpenAPI 3.1, valid schemas, every $ref resolves. --------------------------
check(DOC["openapi"].startswith("3.1"), "openapi: 3.1.x")
for name, schema in DOC["components"]["schemas"].items():
    try:
        jsonschema.Draft202012Validator.check_schema(schema)
    except jsonschema.SchemaError as e:
        check(False, f"components.schemas.{name}: {e.message}")


def refs(node):
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "$ref":
                yield v
            else:
                yield from refs(v)
    elif isinstance(node, list):
        for v in node:
            yield from refs(v)


for ref in set(refs(DOC)):
    node = DOC
    for part in ref.lstrip("#/").split("/"):
        node = node.get(part) if isinstance(node, dict) else None
    check(node is not None, f"$ref {ref} resolves")



def null_phrases(node, at=""):
    """Keys of several words with no value: what an unquoted comma in a flow mapping makes
    ({description: draw time, readback included} has a key 'readback included')."""
    if isinstance(node, dict):
        for k, v in node.items():
            if v is None and isinstance(k, str) and " " in k:
                yield f"{at}/{k}"
            yield from null_phrases(v, f"{at}/{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from null_phrases(v, f"{at}/{i}")


for where in null_phrases(DOC):
    check(False, f"{where}: a phrase read as a key (quote the text that holds a comma)")

# Query defaults said in the document are the code's: the boundary histogram's threshold.
code_default = re.search(r"struct BoundaryOptions \{[^}]*?double threshold = ([\d.]+);",
                         (ROOT / "renderer/filters/boundary.h").read_text()).group(1)
bh = DOC["paths"]["/api/v1/sessions/{id}/boundary-histogram"]["get"]["parameters"]
said = next(p for p in bh if p.get("name") == "threshold")["description"]
check(re.search(r"default ([\d.]+)", said).group(1) == code_default,
      f"boundary-histogram threshold: the document says {said!r}, the code's default is {code_default}")

documented = {(m.upper(), p) for p, item in DOC["paths"].items() for m in METHODS if m in item}

# --- The code: every route it registers is documented. ---------------------------------------
session_path = "/api/v1/sessions/{id}"
registered = set()
for src in (ROOT / "server").rglob("*.cpp"):
    text = src.read_text()
    for m, path in re.findall(r'add\("([A-Z]+)",\s*([^,]+),', text):
        path = path.strip()
        path = path.replace('std::string(kSessionPath) + "', session_path).replace("kSessionPath",
                                                                                   session_path)
        path = path.replace("kUploadPath", "/api/v1/volumes/uploads/{name}")
        registered.add((m, path.strip('"')))
    for m, path in re.findall(r'svr\.(Get|Post|Patch|Delete)\("([^"]+)"', text):
        registered.add((m.upper(), path))
check(len(registered) >= 10, f"found the server's routes in the code ({len(registered)})")
for route in sorted(registered - documented):
    check(False, f"{route[0]} {route[1]} is registered in server/ but not in openapi.yaml")

# --- A real server. ----------------------------------------------------------------------------
server = subprocess.Popen([SERVER, "--port", "0", "--quiet"], stderr=subprocess.PIPE, text=True)
port = None
for line in server.stderr:  # "ivie-server: listening on http://127.0.0.1:PORT/ ..."
    if m := re.search(r"listening on http://[^:]+:(\d+)/", line):
        port = int(m.group(1))
        break
if port is None:
    print("FAIL: the server did not start:", server.stderr.read())
    sys.exit(1)
threading.Thread(target=server.stderr.read, daemon=True).start()  # never a full pipe


def call(method, path, body=None, headers=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(f"http://127.0.0.1:{port}{path}", data=data, method=method,
                                 headers={"Content-Type": "application/json", **(headers or {})})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, dict(r.headers), r.read()
    except urllib.error.HTTPError as e:
        return e.code, dict(e.headers), e.read()


def as_json(raw):
    try:
        return json.loads(raw)
    except ValueError:
        return None


try:
    status, headers, raw = call("POST", "/api/v1/sessions", {"volume": {"path": "demo"}})
    check(status == 201, f"create a session: {status} {raw[:200]}")
    sid = json.loads(raw)["id"]
    check(not valid("SessionVersion", json.loads(raw)), "POST /api/v1/sessions answer")

    # Every documented (method, path) is answered by a route (not "no such route", not 405),
    # and a path's other methods are 405: the server answers exactly what is documented.
    for path, item in DOC["paths"].items():
        concrete = path.replace("{id}", sid)
        for m in METHODS:
            status, headers, raw = call(m.upper(), concrete)
            body = as_json(raw) or {}
            route_missing = status == 404 and body.get("error", {}).get("field") == "path"
            if m in item:
                check(not route_missing and status != 405, f"{m.upper()} {path}: {status} {raw[:160]}")
            else:
                check(status == 405 and m.upper() not in headers.get("Allow", ""),
                      f"{m.upper()} {path} is not documented, so it must be 405: {status}")
            check("X-Ivie-Server" in headers, f"{m.upper()} {path}: X-Ivie-Server header")
            if status >= 400 and body:
                check(not valid("Error", body), f"{m.upper()} {path}: error body {body}")
        if "{id}" in path:  # the DELETE above ended it
            status, _, raw = call("POST", "/api/v1/sessions", {"volume": {"path": "demo"}})
            sid = json.loads(raw)["id"]

    # The statuses of the request itself are documented on every operation that can send them,
    # and the server sends them: an unreadable Range (416), a request line past the library's
    # limit (414), a JSON body declared as text/plain (415, operations with a JSON body).
    for path, item in DOC["paths"].items():
        concrete = path.replace("{id}", sid).replace("{name}", "x.tif")
        for m in METHODS:
            if m not in item or m == "delete":  # a DELETE would end the session
                continue
            statuses = set(item[m]["responses"])
            status, _, raw = call(m.upper(), concrete, headers={"Range": "bytes=oops"})
            check(status == 416 and "416" in statuses, f"{m.upper()} {path} with Range: oops: {status}, documented {sorted(statuses)}")
            status, _, raw = call(m.upper(), concrete + "?" + "x" * 20000)
            check(status == 414 and "414" in statuses, f"{m.upper()} {path} with a 20 kB query: {status}, documented {sorted(statuses)}")
            body = item[m].get("requestBody", {}).get("content", {})
            if "application/json" in body:
                status, _, raw = call(m.upper(), concrete, {"camera": {"zoom": 2}}, {"Content-Type": "text/plain"})
                err = (as_json(raw) or {}).get("error", {})
                check(status == 415 and "415" in statuses and err.get("field") == "Content-Type",
                      f"{m.upper()} {path} with a JSON body as text/plain: {status} {raw[:120]}, documented {sorted(statuses)}")

    # The answers validate against their schemas.
    answers = {
        "Health": call("GET", "/healthz"),
        "FullScene": call("GET", f"/api/v1/sessions/{sid}"),
        "Histogram": call("GET", f"/api/v1/sessions/{sid}/histogram?bins=16"),
        "BoundaryAnswer": call("GET", f"/api/v1/sessions/{sid}/boundary-histogram?scales=1,2"),
        "SessionVersion": call("PATCH", f"/api/v1/sessions/{sid}", {"camera": {"zoom": 2}}),
        "Error": call("PATCH", f"/api/v1/sessions/{sid}", {"camera": {"zoom": "near"}}),
    }
    for name, (status, _, raw) in answers.items():
        problems = valid(name, as_json(raw))
        check(not problems, f"the server's {name} answer ({status}): {problems}")
    status, _, raw = call("GET", "/api/v1/volumes")
    for v in json.loads(raw)["volumes"]:
        check(not valid("VolumeInfo", v), f"volume listing entry {v.get('name')}")
    # GET's scene is re-POSTable: it validates as a body and the server takes it back.
    scene = json.loads(answers["FullScene"][2])
    check(not valid("ScenePatch", scene), "GET /api/v1/sessions/{id} validates as a POST body")
    status, _, raw = call("POST", "/api/v1/sessions", scene)
    check(status == 201, f"the server takes its own scene back: {status} {raw[:200]}")
    status, headers, raw = call("GET", "/api/v1/openapi.yaml")
    check(status == 200 and raw.decode() == (ROOT / "protocol/openapi.yaml").read_text(),
          "/api/v1/openapi.yaml serves protocol/openapi.yaml as built")

    # The examples: fenced ```json blocks of the contract and the docs, inline JSON objects of
    # docs/api.md, tools/demo_scene.json. Scenes go to the server too (volume.path -> demo).
    examples = [("tools/demo_scene.json", json.loads((ROOT / "tools/demo_scene.json").read_text()))]
    texts = {p: (ROOT / p).read_text() for p in ("docs/api.md", "docs/deploy.md",
                                                 "docs/python_client.md") if (ROOT / p).exists()}
    contract = ROOT / "../shared/CONTRACT.md"
    if contract.exists():
        texts["CONTRACT.md"] = contract.read_text()
    for name, text in texts.items():
        for block in re.findall(r"```json\n(.*?)```", text, re.S):
            examples.append((name, json.loads(block)))
    for span in re.findall(r"`(\{[^`]*\})`", texts["docs/api.md"]):
        if isinstance(j := as_json(span), dict):
            examples.append(("docs/api.md (inline)", j))
    check(len(examples) >= 4, f"found the examples ({len(examples)})")
    scene_keys = set(DOC["components"]["schemas"]["ScenePatch"]["properties"])
    for where, ex in examples:
        kind = "Error" if "error" in ex else "ScenePatch" if set(ex) <= scene_keys else None
        check(kind is not None, f"{where}: an example of no known kind: {json.dumps(ex)[:120]}")
        if kind is None:
            continue
        problems = valid(kind, ex)
        check(not problems, f"{where}: example {json.dumps(ex)[:100]}: {problems}")
        if kind == "ScenePatch":
            ex = json.loads(json.dumps(ex))
            ex.setdefault("volume", {})["path"] = "demo"
            status, _, raw = call("POST", "/api/v1/sessions", ex)
            check(status == 201, f"{where}: the server refuses the example: {status} {raw[:200]}")

    # The schema can fail, and fails where the server does (same field named).
    for bad, field in (({"camera": {"zoom": "near"}}, "camera.zoom"),
                       ({"volume": {"path": "demo", "channel": -1}}, "volume.channel"),
                       ({"render": {"mode": "xray"}}, "render.mode"),
                       ({"transfer": {"chain": [{"op": "gaussian"}]}}, "transfer.chain[0].sigma"),
                       ({"transfer": {"chain": [{"op": "median", "size": 4}]}},
                        "transfer.chain[0].size"),
                       ({"image": {"width": 0}}, "image.width"),
                       ({"clip": {"planes": [[1, 0, 0]]}}, "clip.planes[0]"),
                       ({"colour": 1}, "colour")):
        check(bool(valid("ScenePatch", bad)), f"the schema accepts the bad scene {bad}")
        status, _, raw = call("POST", "/api/v1/sessions", {"volume": {"path": "demo"}, **bad}
                              if "volume" not in bad else bad)
        body = as_json(raw) or {}
        check(status == 400 and body.get("error", {}).get("field") == field,
              f"the server on {bad}: {status} {raw[:160]}")
finally:
    server.terminate()
    server.wait(timeout=30)

print(f"{len(failures)} failed" if failures else "openapi: all checks passed")
sys.exit(1 if failures else 0)
