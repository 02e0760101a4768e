#!/usr/bin/env python3
# A small client of ivie-server's HTTP API (docs/api.md, protocol/openapi.yaml) for scripted
# renders: sessions, scene parts, frames as files or numpy arrays, turntables to PNG files.
# Depends on: the Python standard library; numpy only for the *_array methods.
"""IVIE client: scripted volume rendering over HTTP.

    from ivie_client import Client
    ivie = Client("http://127.0.0.1:8080")
    with ivie.session({"volume": {"path": "demo"}}) as s:
        s.update(camera={"azimuth_deg": 30, "elevation_deg": 20})
        s.save_frame("view.png")
        image = s.frame_array()              # (height, width, 3) uint8, row 0 at the top
        s.turntable("turntable", frames=36)  # turntable/frame_000.png ...

A session whose server was lost (a balancer's 502/503 ``session_lost``, or 404 after a restart)
is made again from the scene this client holds, and the call is retried once.
"""
import copy
import json
import os
import struct
import urllib.error
import urllib.parse
import urllib.request
import zlib

__all__ = ["Client", "Session", "IvieError", "decode_png"]


class IvieError(Exception):
    """An error answer: ``status``, and the JSON error's ``code``, ``field`` and ``message``."""

    def __init__(self, status, code, message, field=""):
        super().__init__(f"{status} {code}: {message}" + (f" (field {field})" if field else ""))
        self.status, self.code, self.message, self.field = status, code, message, field


def _merge(base, part):
    """A scene part merged into a scene the way the server merges a PATCH: objects key by key,
    anything else (arrays, numbers) replaced."""
    out = copy.deepcopy(base)
    for key, value in part.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


class Client:
    """The server at ``url`` (``token``: its --token)."""

    def __init__(self, url="http://127.0.0.1:8080", token=None, timeout=120):
        self.url = url.rstrip("/")
        self.token = token
        self.timeout = timeout

    def request(self, method, path, body=None, query=None, headers=None):
        """Sends one request; returns (status, headers, body bytes); raises IvieError for errors."""
        url = self.url + path
        if query:
            url += "?" + urllib.parse.urlencode({k: v for k, v in query.items() if v is not None})
        data = None
        hdrs = dict(headers or {})
        if body is not None:
            data = json.dumps(body).encode()
            hdrs["Content-Type"] = "application/json"
        if self.token:
            hdrs["Authorization"] = "Bearer " + self.token
        req = urllib.request.Request(url, data=data, method=method, headers=hdrs)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as r:
                return r.status, dict(r.headers), r.read()
        except urllib.error.HTTPError as e:
            raw = e.read()
            try:
                err = json.loads(raw)["error"]
                raise IvieError(e.code, err.get("code", ""), err.get("message", ""),
                                err.get("field", "")) from None
            except (ValueError, KeyError, TypeError):
                raise IvieError(e.code, "http", raw[:200].decode("utf-8", "replace")) from None

    def json(self, method, path, body=None, query=None):
        """A request whose answer is JSON (None for 204)."""
        _, _, raw = self.request(method, path, body, query)
        return json.loads(raw) if raw else None

    def health(self):
        """GET /healthz."""
        return self.json("GET", "/healthz")

    def volumes(self):
        """The volumes the server can open (GET /api/v1/volumes)."""
        return self.json("GET", "/api/v1/volumes")["volumes"]

    def render(self, scene, motion=False, format=None, quality=None):
        """One frame of ``scene`` without a session (POST /api/v1/render): the encoded bytes."""
        query = {"motion": int(motion), "format": format, "quality": quality}
        return self.request("POST", "/api/v1/render", scene, query)[2]

    def render_array(self, scene):
        """One frame of ``scene`` as a numpy array (height, width, 3), uint8 RGB."""
        return _rgb(decode_png(self.render(scene, format="png")))

    def session(self, scene=None, motion_budget_ms=None):
        """A new session showing ``scene`` (default: the demo volume)."""
        return Session(self, scene or {"volume": {"path": "demo"}}, motion_budget_ms)


class Session:
    """A server-side session and the scene this client holds for it (to make it again when its
    server is lost). Use it as a context manager to delete it at the end."""

    def __init__(self, client, scene, motion_budget_ms=None):
        self.client = client
        self.scene = copy.deepcopy(scene)
        self.settings = {} if motion_budget_ms is None else {"motion_budget_ms": motion_budget_ms}
        self.recreated = 0
        self.id = None
        self._create()

    def _create(self):
        body = dict(self.scene)
        if self.settings:
            body["session"] = self.settings
        self.id = self.client.json("POST", "/api/v1/sessions", body)["id"]

    @property
    def path(self):
        return "/api/v1/sessions/" + self.id

    def _call(self, method, suffix="", body=None, query=None):
        try:
            return self.client.request(method, self.path + suffix, body, query)
        except IvieError as e:
            lost = e.status == 502 or (e.status in (503, 404) and e.code in ("session_lost",
                                                                             "not_found"))
            if not lost or e.field not in ("id", ""):
                raise
            self.recreated += 1
            self._create()
            return self.client.request(method, self.path + suffix, body, query)

    def _patched(self, part, method, suffix, query=None):
        """Sends scene parts with ``method`` (PATCH, or POST .../frame) and records them."""
        _, _, raw = self._call(method, suffix, part, query)
        if "session" in part:
            self.settings.update(part["session"])
        self.scene = _merge(self.scene, {k: v for k, v in part.items() if k != "session"})
        return raw

    def update(self, part=None, **parts):
        """Merges scene parts (``update(camera={...})`` or ``update({"camera": {...}})``);
        returns the new version."""
        return json.loads(self._patched(dict(part or {}, **parts), "PATCH", ""))["version"]

    def update_frame(self, part=None, motion=False, format="jpeg", quality=None, **parts):
        """Merges scene parts as update() does and returns the frame of the new scene, in one
        round trip (POST .../frame with the parts)."""
        query = {"motion": int(motion), "format": format, "quality": quality}
        return self._patched(dict(part or {}, **parts), "POST", "/frame", query)

    def get(self):
        """The server's whole scene of this session (with defaults filled in)."""
        return json.loads(self._call("GET")[2])

    def frame(self, motion=False, format="jpeg", quality=None):
        """The current frame's encoded bytes."""
        query = {"motion": int(motion), "format": format, "quality": quality}
        return self._call("GET", "/frame", query=query)[2]

    def frame_array(self, motion=False):
        """The current frame as a numpy array (height, width, 3), uint8 RGB, row 0 the top."""
        return _rgb(decode_png(self.frame(motion, format="png")))

    def save_frame(self, path, motion=False, quality=None, part=None):
        """Writes the current frame to ``path`` (.png or .jpg/.jpeg); returns the path. ``part``:
        scene parts applied first, in the same round trip (update_frame)."""
        ext = os.path.splitext(path)[1].lower()
        if ext not in (".png", ".jpg", ".jpeg"):
            raise ValueError(f"{path}: the name must end in .png, .jpg or .jpeg")
        format = "png" if ext == ".png" else "jpeg"
        if part:
            data = self.update_frame(part, motion, format, quality)
        else:
            data = self.frame(motion, format, quality)
        with open(path, "wb") as f:
            f.write(data)
        return path

    def histogram(self, bins=256, channel=None):
        """The histogram of the chain's output; ``channel``: that entry of the scene's
        ``channels`` (its own chain's output; default the first)."""
        query = {"bins": bins, "channel": channel}
        return json.loads(self._call("GET", "/histogram", query=query)[2])

    def boundary_histogram(self, **options):
        """The boundary histogram and its iso-values (options as in docs/api.md, ``channel``
        included)."""
        query = {k: (str(v).lower() if isinstance(v, bool) else v) for k, v in options.items()}
        return json.loads(self._call("GET", "/boundary-histogram", query=query)[2])

    def slice_array(self, axis, index, width=None, height=None):
        """Voxel plane ``index`` along ``axis`` (x, y, z), classified, as an RGB numpy array."""
        query = {"axis": axis, "index": index, "format": "png", "width": width, "height": height}
        return _rgb(decode_png(self._call("GET", "/slice", query=query)[2]))

    def turntable(self, folder, frames=36, elevation_deg=None, start_deg=0.0):
        """Renders ``frames`` still frames at evenly spaced azimuths to folder/frame_NNN.png;
        returns the paths, one round trip each. The camera is left at the last view."""
        if frames < 1:
            raise ValueError("frames must be at least 1")
        os.makedirs(folder, exist_ok=True)
        paths = []
        for i in range(frames):
            camera = {"azimuth_deg": start_deg + 360.0 * i / frames}
            if elevation_deg is not None:
                camera["elevation_deg"] = elevation_deg
            path = os.path.join(folder, f"frame_{i:03d}.png")
            paths.append(self.save_frame(path, part={"camera": camera}))
        return paths

    def close(self):
        """Ends the session (a lost one is already gone)."""
        if self.id is None:
            return
        try:
            self.client.request("DELETE", self.path)
        except IvieError as e:
            if e.status not in (404, 502, 503):
                raise
        self.id = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _rgb(image):
    """An image's colour channels: the frames are opaque, their alpha channel says nothing."""
    return image[:, :, :3] if image.shape[2] == 4 else image


def _unfilter(raw, height, stride, bpp):
    """The PNG scanline filters undone (none, sub, up, average, Paeth), as bytes."""
    out = bytearray(height * stride)
    prev = bytearray(stride)
    pos = 0
    for y in range(height):
        kind = raw[pos]
        line = bytearray(raw[pos + 1:pos + 1 + stride])
        pos += 1 + stride
        if kind == 1:
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 0xFF
        elif kind == 2:
            line = bytearray((a + b) & 0xFF for a, b in zip(line, prev))
        elif kind == 3:
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 0xFF
        elif kind == 4:
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
                line[i] = (line[i] + pred) & 0xFF
        elif kind != 0:
            raise ValueError(f"PNG: unknown filter type {kind} in row {y}")
        out[y * stride:(y + 1) * stride] = line
        prev = line
    return bytes(out)


def decode_png(data):
    """A PNG (8-bit grey, grey+alpha, RGB or RGBA, not interlaced: what ivie-server writes) as a
    numpy uint8 array (height, width, channels); zlib and numpy only."""
    import numpy as np

    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError("not a PNG")
    pos, idat, header = 8, [], None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        chunk = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat.append(chunk)
        elif kind == b"IEND":
            break
    if header is None:
        raise ValueError("PNG: no IHDR")
    width, height, depth, color, _, _, interlace = header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace:
        raise ValueError(f"PNG: only 8-bit, non-interlaced grey/RGB(A) (depth {depth}, "
                         f"colour type {color}, interlace {interlace})")
    raw = zlib.decompress(b"".join(idat))
    pixels = _unfilter(raw, height, width * channels, channels)
    return np.frombuffer(pixels, dtype=np.uint8).reshape(height, width, channels)
