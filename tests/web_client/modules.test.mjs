// Unit tests of the web client's browser-free modules (camera maths, scene links, colour maps,
// ZIP writer) under node, each against an independent reference. Depends on: node (node:test,
// zlib), python3 (zipfile, as an independent ZIP reader), web_client/js.
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { test } from 'node:test';
import zlib from 'node:zlib';

const js = new URL('../../web_client/js/', import.meta.url);
const cam = await import(new URL('camera.js', js));
const { makeZip, crc32 } = await import(new URL('zip.js', js));
const { sceneToHash, sceneFromHash, defaultScene } = await import(new URL('scene.js', js));
const cm = await import(new URL('colormaps.js', js));

const sub = (a, b) => a.map((x, i) => x - b[i]);
const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
const len = (a) => Math.sqrt(dot(a, a));
// Camera positions are sums of a few products of numbers of size ~100: 1e-9 relative is far
// above double rounding and far below anything visible.
const near = (a, b, tol = 1e-9) => a.forEach((x, i) => assert.ok(Math.abs(x - b[i]) <= tol * Math.max(1, Math.abs(b[i])), `${a} vs ${b}`));

const box = cam.volumeBox([133, 130, 45], [0.5119, 0.5119, 0.4994]);

test('the orbit shorthand equals VTK-style Azimuth then Elevation applied to the default camera', () => {
  // Reference: start on +z looking down -z with up +y at distance r / sin 15°, turn about the
  // view-up (azimuth), then about the camera's right axis (elevation), as VTK does.
  const center = box.hi.map((x) => x / 2);
  const r = len(box.hi) / 2;
  const d = r / Math.sin((15 * Math.PI) / 180);
  let ref = { eye: [center[0], center[1], center[2] + d], center, up: [0, 1, 0], projection: 'perspective', fov_y_deg: 30 };
  ref = cam.turn(ref, [0, 1, 0], (35 * Math.PI) / 180);
  ref = cam.turn(ref, cam.frame(ref).right, (-25 * Math.PI) / 180);
  const got = cam.orbitCamera(box, { azimuth_deg: 35, elevation_deg: 25, zoom: 2 });
  near(got.eye, ref.eye);
  near(got.up, ref.up);
  assert.equal(got.fov_y_deg, 15, 'fov = 30° / zoom');
});

test('arcball drags turn about the centre, keep the distance, and undo when reversed', () => {
  const c0 = cam.orbitCamera(box, {});
  const c1 = cam.arcball(c0, [0.1, 0.2], [0.4, -0.1]);
  assert.ok(Math.abs(len(sub(c1.eye, c1.center)) - len(sub(c0.eye, c0.center))) < 1e-9 * len(c0.eye));
  assert.ok(Math.abs(dot(cam.frame(c1).forward, c1.up)) < 1e-9, 'up stays orthogonal to the view');
  assert.ok(len(sub(c1.eye, c0.eye)) > 1, 'the camera moved');
  const back = cam.arcball(c1, [0.4, -0.1], [0.1, 0.2]);
  near(back.eye, c0.eye, 1e-9);
  // A drag to the right turns the volume to the right: the eye moves to the camera's left.
  const right = cam.arcball(c0, [0, 0], [0.2, 0]);
  assert.ok(dot(sub(right.eye, c0.eye), cam.frame(c0).right) < 0);
});

test('pan moves eye and centre together; zoom and projection switches keep the view height', () => {
  const c0 = cam.orbitCamera(box, {});
  const p = cam.pan(c0, 0.5, 0);
  near(sub(p.eye, c0.eye), sub(p.center, c0.center));
  // Half a view height: the shift is 0.5 * d * tan(fov / 2).
  const h = len(sub(c0.eye, c0.center)) * Math.tan((15 * Math.PI) / 180);
  assert.ok(Math.abs(len(sub(p.center, c0.center)) - 0.5 * h) < 1e-9 * h);
  const z = cam.zoom(c0, 2, box);
  assert.ok(Math.abs(len(sub(z.eye, z.center)) - len(sub(c0.eye, c0.center)) / 2) < 1e-9 * h);
  const o = cam.withProjection(c0, 'orthographic');
  assert.ok(Math.abs(o.parallel_scale - h) < 1e-9 * h, 'orthographic parallel_scale = view half height');
});

test('view interpolation starts and ends on the views', () => {
  const a = cam.orbitCamera(box, { azimuth_deg: 0 });
  const b = cam.orbitCamera(box, { azimuth_deg: 90, elevation_deg: 30 });
  near(cam.interpolate(a, b, 0).eye, a.eye);
  near(cam.interpolate(a, b, 1).eye, b.eye);
  const m = cam.interpolate(a, b, 0.5);
  assert.ok(Math.abs(dot(cam.frame(m).forward, m.up)) < 1e-9);
});

test('a scene survives the #scene= link, non-ASCII included, and a damaged link is an error', () => {
  const s = defaultScene();
  s.volume.path = 'µ-stack ü.tif';
  s.transfer.chain = [{ op: 'gaussian', sigma: [1, 1, 0.5], enabled: true }];
  const back = sceneFromHash(sceneToHash(s));
  for (const k of ['volume', 'camera', 'transfer', 'render']) assert.deepEqual(back[k], s[k]);
  assert.equal(back.image, undefined, 'the image size is not part of a link');
  assert.match(sceneToHash(s), /^#scene=[A-Za-z0-9_-]+$/, 'base64url, no padding');
  assert.equal(sceneFromHash('#other=1'), null);
  assert.throws(() => sceneFromHash('#scene=AAAA'), /cannot be read/);
});

test('colour maps: interpolation, recolouring keeps opacity, percentiles of a uniform histogram', () => {
  const map = [[0, 0, 0, 0, 0], [100, 1, 1, 1, 0.4]];
  assert.deepEqual(cm.mapAt(map, 25), [0.25, 0.25, 0.25, 0.1]);
  assert.deepEqual(cm.mapAt(map, -5), [0, 0, 0, 0], 'clamped below');
  const fire = cm.recolor(map, 'fire');
  for (const p of fire) assert.ok(Math.abs(p[4] - cm.mapAt(map, p[0])[3]) < 1e-12, 'opacity kept');
  assert.deepEqual(fire.map((p) => p.slice(1, 4)).at(-1), [1, 1, 0.85]);
  // 100 equal bins over [0, 1000]: the p-th percentile of a uniform distribution is 1000 p.
  const hist = { counts: Array(100).fill(7), lo: 0, hi: 1000 };
  assert.ok(Math.abs(cm.percentile(hist, 0.01) - 10) < 1e-9);
  assert.ok(Math.abs(cm.percentile(hist, 0.995) - 995) < 1e-9);
});

test('the ZIP writer makes an archive that an independent reader (Python zipfile) accepts', async () => {
  const files = [
    { name: 'frame_0000.png', bytes: new Uint8Array([1, 2, 3, 4, 5]) },
    { name: 'frame_0001.png', bytes: new Uint8Array(70000).map((_, i) => (i * 7) & 255) },
  ];
  assert.equal(crc32(files[1].bytes), zlib.crc32(files[1].bytes), 'CRC-32 as zlib computes it');
  const blob = makeZip(files);
  const file = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-zip-')), 'f.zip');
  fs.writeFileSync(file, Buffer.from(await blob.arrayBuffer()));
  const py = 'import sys, zipfile, json; z = zipfile.ZipFile(sys.argv[1]); assert z.testzip() is None; ' +
    'print(json.dumps([[i.filename, list(z.read(i))[:5], i.file_size] for i in z.infolist()]))';
  const out = JSON.parse(execFileSync('python3', ['-c', py, file]).toString());
  assert.deepEqual(out, [['frame_0000.png', [1, 2, 3, 4, 5], 5], ['frame_0001.png', [0, 7, 14, 21, 28], 70000]]);
});
