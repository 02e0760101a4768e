#!/usr/bin/env python3
# clients/python/ivie_client.py against a real ivie-server on loopback: sessions, scene parts,
# frames as arrays and files, turntables, recreation of a lost session, the PNG decoder against an
# independent encoder of every filter type, and the example of docs/python_client.md run as is.
# Depends on: python3-numpy (Debian; exit 77 = skipped without it), ivie-server.
"""usage: test_python_client.py IVIE_SERVER_EXE SOURCE_ROOT"""
import os
import pathlib
import re
import struct
import subprocess
import sys
import tempfile
import threading
import unittest
import zlib

try:
    import numpy as np
except ImportError:
    print("SKIP: numpy is missing (apt-get install python3-numpy)")
    sys.exit(77)

SERVER, ROOT = sys.argv[1], pathlib.Path(sys.argv[2]).resolve()
sys.path.insert(0, str(ROOT / "clients/python"))
import ivie_client  # noqa: E402

URL = None


def encode_png(image, filter_type):
    """An independent PNG encoder: every row with `filter_type` (0-4), as the PNG spec says."""
    h, w, c = image.shape
    bpp, stride = c, w * c
    rows, prev = [], bytes(stride)
    for y in range(h):
        line = image[y].tobytes()
        out = bytearray(stride)
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            cc = prev[i - bpp] if i >= bpp else 0
            if filter_type == 0:
                pred = 0
            elif filter_type == 1:
                pred = a
            elif filter_type == 2:
                pred = b
            elif filter_type == 3:
                pred = (a + b) // 2
            else:
                p = a + b - cc
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - cc)
                pred = a if pa <= pb and pa <= pc else b if pb <= pc else cc
            out[i] = (line[i] - pred) & 0xFF
        rows.append(bytes([filter_type]) + bytes(out))
        prev = line

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    color = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b""))


class PngDecoder(unittest.TestCase):
    def test_every_filter_and_colour_type(self):
        rng = np.random.default_rng(7)
        for channels in (1, 2, 3, 4):
            image = rng.integers(0, 256, size=(5, 7, channels), dtype=np.uint8)
            for f in range(5):
                decoded = ivie_client.decode_png(encode_png(image, f))
                np.testing.assert_array_equal(decoded, image, err_msg=f"filter {f}, {channels} ch")

    def test_refuses_what_it_cannot_read(self):
        with self.assertRaises(ValueError):
            ivie_client.decode_png(b"GIF89a")


SCENE = {"volume": {"path": "demo"}, "image": {"width": 64, "height": 48},
         "transfer": {"colormap": [[100, 0, 0, 0, 0], [1200, 1, 1, 1, 0.3]]},
         "camera": {"azimuth_deg": 10, "elevation_deg": 15}}


def turned(a, b):
    """True when two views differ by more than a quarter of the first's mean brightness: the
    demo cell's box is 192x192x48, so a quarter turn changes most of what is seen (measured: 0.58
    of the mean at 64x48), and equal views differ by 0."""
    return np.abs(a.astype(int) - b.astype(int)).mean() > 0.25 * a.mean()


class AgainstServer(unittest.TestCase):
    def setUp(self):
        self.ivie = ivie_client.Client(URL)

    def test_health_and_volumes(self):
        self.assertEqual(self.ivie.health()["status"], "ok")
        self.assertEqual(self.ivie.volumes()[0]["name"], "demo")

    def test_session_frames_and_parts(self):
        with self.ivie.session(SCENE) as s:
            a = s.frame_array()
            self.assertEqual(a.shape, (48, 64, 3))
            self.assertEqual(a.dtype, np.uint8)
            self.assertGreater(int(a.max()), 40)  # the cell is drawn...
            self.assertEqual(a[0, 0].tolist(), [0, 0, 0])  # ...over the black background
            version = s.update(camera={"azimuth_deg": 100})
            self.assertEqual(version, 2)
            self.assertEqual(s.get()["camera"]["azimuth_deg"], 100)
            self.assertEqual(s.scene["camera"], {"azimuth_deg": 100, "elevation_deg": 15})
            b = s.frame_array()
            self.assertTrue(turned(a, b))  # a new view
            # The stateless render of the held scene is the session's frame.
            c = self.ivie.render_array(s.scene)
            np.testing.assert_array_equal(b, c)
            self.assertEqual(s.histogram(bins=8)["bins"], 8)
            self.assertEqual(s.histogram(bins=8, channel=0)["bins"], 8)
            with self.assertRaises(ivie_client.IvieError) as e:
                s.histogram(channel=5)
            self.assertEqual(e.exception.field, "channel")
            # One round trip: the parts and the frame of the new scene.
            png = s.update_frame(camera={"azimuth_deg": 200}, format="png")
            self.assertEqual(s.scene["camera"]["azimuth_deg"], 200)
            self.assertEqual(s.get()["camera"]["azimuth_deg"], 200)
            self.assertTrue(turned(b, ivie_client._rgb(ivie_client.decode_png(png))))
            s.update(camera={"azimuth_deg": 100})
            self.assertIn("iso_values", s.boundary_histogram(bins=32, percentile=True))
            plane = s.slice_array("z", 10)
            self.assertEqual(plane.ndim, 3)
            with tempfile.TemporaryDirectory() as d:
                jpg = s.save_frame(os.path.join(d, "f.jpg"))
                self.assertEqual(open(jpg, "rb").read(3), b"\xff\xd8\xff")
                with self.assertRaises(ValueError):
                    s.save_frame(os.path.join(d, "f.gif"))

    def test_turntable(self):
        with self.ivie.session(SCENE) as s, tempfile.TemporaryDirectory() as d:
            calls = []
            send = s.client.request
            s.client.request = lambda *a, **k: calls.append(a[:2]) or send(*a, **k)
            paths = s.turntable(d, frames=4, elevation_deg=10)
            s.client.request = send
            # One round trip per frame: its camera with it (POST .../frame).
            self.assertEqual([m for m, _ in calls], ["POST"] * 4)
            self.assertEqual([os.path.basename(p) for p in paths],
                             [f"frame_{i:03d}.png" for i in range(4)])
            frames = [ivie_client.decode_png(pathlib.Path(p).read_bytes())[:, :, :3] for p in paths]
            self.assertTrue(all(f.shape == (48, 64, 3) for f in frames))
            # A quarter turn apart, the views differ.
            self.assertTrue(turned(frames[0], frames[1]))
            self.assertEqual(s.get()["camera"]["azimuth_deg"], 270)

    def test_errors_name_the_field(self):
        with self.ivie.session(SCENE) as s:
            with self.assertRaises(ivie_client.IvieError) as e:
                s.update(camera={"zoom": "near"})
            self.assertEqual((e.exception.status, e.exception.field), (400, "camera.zoom"))

    def test_a_lost_session_is_made_again(self):
        s = self.ivie.session(SCENE)
        s.update(camera={"azimuth_deg": 55})
        old = s.id
        self.ivie.request("DELETE", s.path)  # gone behind the client's back (as in a restart)
        a = s.frame_array()
        self.assertEqual(s.recreated, 1)
        self.assertNotEqual(s.id, old)
        self.assertEqual(s.get()["camera"]["azimuth_deg"], 55)  # from the scene it held
        self.assertEqual(a.shape, (48, 64, 3))
        s.close()

    def test_the_documented_example_runs(self):
        text = (ROOT / "docs/python_client.md").read_text()
        code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
        with tempfile.TemporaryDirectory() as d:
            env = dict(os.environ, IVIE_URL=URL, PYTHONPATH=str(ROOT / "clients/python"))
            r = subprocess.run([sys.executable, "-c", code], cwd=d, env=env, capture_output=True,
                               text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertTrue(os.path.exists(os.path.join(d, "turntable", "frame_011.png")))


def main():
    global URL
    server = subprocess.Popen([SERVER, "--port", "0", "--quiet"], stderr=subprocess.PIPE,
                              text=True)
    try:
        for line in server.stderr:
            if m := re.search(r"listening on (http://[^/]+)/", line):
                URL = m.group(1)
                break
        threading.Thread(target=server.stderr.read, daemon=True).start()  # never a full pipe
        if URL is None:
            print("the server did not start")
            return 1
        result = unittest.main(argv=[sys.argv[0], "-v"], exit=False).result
        return 0 if result.wasSuccessful() else 1
    finally:
        server.terminate()
        server.wait(timeout=30)


if __name__ == "__main__":
    sys.exit(main())
