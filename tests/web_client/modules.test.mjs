// Unit tests of the web client's browser-free modules (camera maths, scene links, colour maps,
// ZIP writer, input checks, error wording, undo history, frame scheduling against a stand-in
// server) under node, each against an independent reference. Depends on: node (node:test,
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
const { checkNumber, checkList } = await import(new URL('validate.js', js));
const { plainReason, plainMessage, plainWords, fieldLabel } = await import(new URL('errors.js', js));
const { History } = await import(new URL('history.js', js));
const { FrameScheduler, MAX_IN_FLIGHT } = await import(new URL('frames.js', js));
const { checkWindow, rewindow, windowOf, windowMap } = await import(new URL('channels.js', js));
const { withDefaults } = await import(new URL('scene.js', js));
const { timeSteps } = await import(new URL('movie.js', js));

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
  assert.equal(back.image.quality, 90);
  assert.deepEqual(Object.keys(back.image), ['quality'], 'the image size is not part of a link');
  // The overlays are (issue 22: a reloaded link lost the scale bar, axes and box).
  const drawn = sceneFromHash(sceneToHash({ ...s, image: { ...s.image, scale_bar: true, axes: true, box: false } }));
  assert.deepEqual(drawn.image, { scale_bar: true, axes: true, box: false, quality: 90 });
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

test('number checks refuse letters, out-of-range, fractional and even values in the control\'s words', () => {
  const fov = { label: 'Field of view', min: 1, max: 179, unit: '°' };
  assert.deepEqual(checkNumber('30', fov), { value: 30 });
  assert.equal(checkNumber('500', fov).error, 'Field of view must be between 1° and 179° (not 500°).');
  assert.match(checkNumber('', fov, true).error, /^Field of view needs a number between 1° and 179°/);
  assert.match(checkNumber('abc', fov).error, /“abc” is not a number/);
  assert.match(checkNumber('1e999', fov).error, /not a number/, 'Infinity is not a number a user means');
  const opacity = { label: 'Opacity', min: 0, max: 1 };
  assert.match(checkNumber('-1', opacity).error, /between 0 and 1 \(not -1\)/);
  assert.match(checkNumber('5', opacity).error, /between 0 and 1 \(not 5\)/);
  const size = { label: 'size', min: 3, max: 7, odd: true };
  // A few odd sizes are named exactly as the server allows them (issue 22: '3 or 5' for a median
  // that also takes 7).
  assert.equal(checkNumber('4', size).error, 'size must be 3, 5 or 7 (not 4).');
  assert.equal(checkNumber('9', size).error, 'size must be 3, 5 or 7 (not 9).');
  assert.equal(checkNumber('3.5', size).error, 'size must be 3, 5 or 7 (not 3.5).');
  assert.equal(checkNumber('', size, true).error, 'size needs one of 3, 5 or 7.');
  assert.deepEqual(checkNumber('5', size), { value: 5 });
  assert.deepEqual(checkNumber('7', size), { value: 7 });
  const wide = { label: 'size', min: 1, max: 15, odd: true };
  assert.equal(checkNumber('4', wide).error, 'size must be odd, between 1 and 15: the nearest are 3 and 5 (not 4).');
  assert.match(checkNumber('3.5', wide).error, /whole number/);
  assert.match(checkNumber('0', { label: 'width', min: 0, minOpen: true }).error, /more than 0/);
  assert.deepEqual(checkList('80, 140;200', { label: 'An iso value' }), { value: [80, 140, 200] });
  assert.match(checkList('80, x', { label: 'An iso value' }).error, /“x” is not a number/);
});

test('server errors are said once, in the page\'s words, without interval jargon', () => {
  const e = { field: 'camera.fov_y_deg', message: 'camera.fov_y_deg: camera.fov_y_deg: must be in (0, 179]' };
  assert.equal(plainMessage(e), 'Field of view must be more than 0 and at most 179');
  assert.equal(plainReason('transfer.chain[0].width: must be in (0, 1e+30]'), 'must be more than 0');
  assert.equal(plainReason('x: must be in [1, 200]'), 'must be between 1 and 200');
  assert.equal(fieldLabel('transfer.chain[1].sigma'), 'Stage 2 sigma');
  assert.equal(fieldLabel('render.slices'), 'Still quality');
  assert.equal(fieldLabel('render.iso.values[2]'), 'Iso values', 'the nearest labelled parent');
  assert.equal(plainMessage({ field: '', message: 'the server cannot be reached' }), 'The server cannot be reached');
  // The loaders' words (issue 22 item 9).
  const tiff = plainReason("volume.path: 'uploads/notes.tif': wrong magic bytes for a TIFF file (expected II*\\0 or MM\\0*)");
  assert.doesNotMatch(tiff, /magic|II\*/);
  assert.match(tiff, /^this is not a TIFF image.*save it from Fiji as TIFF/, 'said once, without the field or file name');
  assert.equal(plainWords('3 time points: volume.time picks one (the first by default)'), '3 time points: the Time point slider picks one (the first is shown)');
  assert.match(plainWords('z spacing not stored: set equal to the x spacing'), /no z-step.*Voxel size/);
});

test('undo history: records changes only, undo/redo walk it, a new edit drops the redo branch', () => {
  const h = new History(3);
  assert.ok(h.record({ a: 1 }));
  assert.ok(!h.record({ a: 1 }), 'an unchanged state is not a step');
  h.record({ a: 2 });
  h.record({ a: 3 });
  assert.deepEqual(h.undo(), { a: 2 });
  assert.deepEqual(h.undo(), { a: 1 });
  assert.equal(h.undo(), null);
  assert.deepEqual(h.redo(), { a: 2 });
  h.record({ a: 9 });
  assert.ok(!h.canRedo(), 'a new edit after undo drops what was undone');
  h.record({ a: 10 });
  assert.deepEqual(h.states.map((s) => s.a), [2, 9, 10], 'the oldest state goes beyond the limit');
});

test('colour maps: a restored map names its preset, an edited one is custom', () => {
  assert.equal(cm.presetOf(cm.ramp('fire', 10, 500, 0.3)), 'fire');
  assert.equal(cm.presetOf(cm.recolor([[0, 0, 0, 0, 0], [255, 1, 1, 1, 0.2]], 'viridis')), 'viridis');
  assert.equal(cm.presetOf([[0, 0, 0, 0, 0], [255, 1, 1, 1, 0.2]]), 'grey');
  assert.equal(cm.presetOf([[0, 0, 0, 0, 0], [255, 0.3, 0.9, 0.1, 0.2]]), 'custom');
});

// Waits for the still frame that follows motion (restMs later) and for the queue to drain.
async function settle(s) {
  await new Promise((r) => setTimeout(r, s.restMs + 20));
  await s.idle();
}

// A stand-in for the server's session routes: a patch (PATCH, or the body of POST .../frame)
// refuses camera.fov_y_deg > 179 and render.slices < 0 (as the server does) and skips the sections
// a newer X-Ivie-Seq has set; frames answer after `frameMs` with the version they show.
function fakeServer({ frameMs = 20 } = {}) {
  const server = { scene: {}, version: 1, patches: [], seqs: {}, inFlight: 0, maxInFlight: 0, frames: 0, posts: 0 };
  const answer = (status, body, headers = {}) => new Response(JSON.stringify(body), { status, headers: { 'Content-Type': 'application/json', ...headers } });
  const apply = (init) => {
    const patch = JSON.parse(init.body);
    server.patches.push(patch);
    if (patch.camera && patch.camera.fov_y_deg > 179) return answer(400, { error: { code: 'invalid_field', field: 'camera.fov_y_deg', message: 'camera.fov_y_deg: must be in (0, 179]' } });
    if (patch.render && patch.render.slices < 0) return answer(400, { error: { code: 'invalid_field', field: 'render.slices', message: 'render.slices: must be in [0, 16384]' } });
    const seq = Number(init.headers['X-Ivie-Seq']);
    for (const [k, v] of Object.entries(patch)) {
      if ((server.seqs[k] ?? 0) > seq) continue;
      server.seqs[k] = seq;
      server.scene[k] = v;
    }
    ++server.version;
    return null;
  };
  globalThis.fetch = async (url, init = {}) => {
    if (init.method === 'PATCH') return apply(init) || answer(200, { version: server.version });
    if (init.method === 'POST' && init.body !== undefined) {
      server.posts++;
      const refused = apply(init);
      if (refused) return refused;
    }
    server.inFlight++;
    server.maxInFlight = Math.max(server.maxInFlight, server.inFlight);
    const version = server.version;
    await new Promise((r) => setTimeout(r, frameMs));
    server.inFlight--;
    server.frames++;
    return new Response(new Uint8Array([1]), { status: 200, headers: { 'X-Ivie-Scene-Version': String(version) } });
  };
  return server;
}

test('scheduler: a refused section goes back to the accepted value and the rest still goes through', async () => {
  const server = fakeServer();
  const rejected = [];
  const s = new FrameScheduler({ sessionId: 'x', accepted: { camera: { fov_y_deg: 30 }, render: { slices: 0 } },
    onFrame: () => {}, onError: (e) => assert.fail(`unexpected error ${e.message}`),
    onRejected: (section, value, err) => rejected.push([section, value, err.field]) });
  s.change({ camera: { fov_y_deg: 500 }, render: { slices: 64 } });
  await s.idle();
  assert.deepEqual(rejected, [['camera', { fov_y_deg: 30 }, 'camera.fov_y_deg']]);
  assert.deepEqual(server.scene.render, { slices: 64 }, 'the valid section of the same change was sent again alone');
  // Later camera changes (a drag) are not poisoned by the refused value.
  s.change({ camera: { fov_y_deg: 31 } }, { motion: true });
  await settle(s);
  assert.deepEqual(server.scene.camera, { fov_y_deg: 31 });
  assert.deepEqual(s.accepted.camera, { fov_y_deg: 31 });
});

test(`scheduler: one round trip per frame, at most ${MAX_IN_FLIGHT} in flight, patches numbered in order, idle at the end`, async () => {
  const server = fakeServer({ frameMs: 30 });
  let shown = 0;
  const s = new FrameScheduler({ sessionId: 'x', accepted: {}, onFrame: () => shown++, onError: (e) => assert.fail(e.message) });
  for (let i = 0; i < 20; i++) {
    s.change({ camera: { i } }, { motion: true });
    await new Promise((r) => setTimeout(r, 5));
  }
  await settle(s);
  assert.equal(server.maxInFlight, MAX_IN_FLIGHT, 'the pipeline was used');
  assert.deepEqual(server.scene.camera, { i: 19 }, 'the newest change reached the server');
  assert.ok(server.patches.every((p, k) => k === 0 || p.camera.i > server.patches[k - 1].camera.i), 'patches in order');
  assert.equal(server.posts, server.patches.length, 'each motion patch travelled with its frame');
  assert.deepEqual(s.accepted.camera, { i: 19 });
  assert.ok(shown > 0);
});

test('scheduler: an older patch that arrives after a newer one does not undo it', async () => {
  const server = fakeServer({ frameMs: 5 });
  // The second request overtakes the first on the way (another connection): the server sees
  // seq 2, then seq 1, and keeps the camera of seq 2.
  const fetch = globalThis.fetch;
  let first = null;
  globalThis.fetch = async (url, init = {}) => {
    if (init.headers && init.headers['X-Ivie-Seq'] === '1') {
      await new Promise((r) => (first = r));
    } else if (first) {
      const res = await fetch(url, init);
      first();
      return res;
    }
    return fetch(url, init);
  };
  const s = new FrameScheduler({ sessionId: 'x', accepted: {}, onFrame: () => {}, onError: (e) => assert.fail(e.message) });
  s.change({ camera: { i: 1 } }, { motion: true });
  s.change({ camera: { i: 2 } }, { motion: true });
  await settle(s);
  assert.deepEqual(server.scene.camera, { i: 2 });
  assert.deepEqual(s.accepted.camera, { i: 2 });
});

test('a channel window reads the server default map and writes a one-colour ramp; links keep channels', () => {
  // The server's default map rises as a cube over the window (docs/api.md "Default channels").
  const cubic = [[100, 1, 0, 1, 0], [300, 1, 0, 1, 0.0375], [500, 1, 0, 1, 0.3]];
  const w = windowOf(cubic);
  assert.deepEqual(w, { color: [1, 0, 1], lo: 100, hi: 500, opacity: 0.3 });
  assert.deepEqual(windowMap({ ...w, hi: 400 }), [[100, 1, 0, 1, 0], [400, 1, 0, 1, 0.3]]);
  // A new window keeps the curve's shape (its middle point halfway, same opacity) and recolours.
  assert.deepEqual(rewindow(cubic, { hi: 900, color: [0, 1, 0] }), [[100, 0, 1, 0, 0], [500, 0, 1, 0, 0.0375], [900, 0, 1, 0, 0.3]]);
  assert.deepEqual(rewindow([[0, 1, 1, 1, 0], [10, 1, 1, 1, 0.5]], { lo: 2 }), [[2, 1, 1, 1, 0], [10, 1, 1, 1, 0.5]]);
  // A link's channels stay an array (one level of defaults must not turn it into an object).
  const channels = [{ channel: 0, colormap: cubic }];
  const back = withDefaults(sceneFromHash(sceneToHash({ ...defaultScene(), channels, clip: { box: null } })));
  assert.deepEqual(back.channels, channels);
  assert.deepEqual(back.clip, { box: null });
});

test('a channel window blames the field typed in and refuses values the channel cannot hold', () => {
  const u16 = { min: 0, max: 65535, bits: 16 };
  assert.deepEqual(checkWindow('100', '900', { changed: 'lo', allowed: u16 }), { lo: 100, hi: 900 });
  // Low typed above high: low is at fault; high typed below low: high is.
  assert.deepEqual(checkWindow('50000', '38378', { changed: 'lo', allowed: u16 }),
    { error: 'Contrast low must be less than contrast high, 38378 (not 50000).', which: 'lo' });
  assert.deepEqual(checkWindow('50000', '38378', { changed: 'hi', allowed: u16 }),
    { error: 'Contrast high must be more than contrast low, 50000 (not 38378).', which: 'hi' });
  // Beyond the type: the one out of range is at fault, whichever was typed last.
  const huge = { error: 'Contrast high must be between 0 and 65535 (not 4.00e+9). This channel holds 16-bit values.', which: 'hi' };
  assert.deepEqual(checkWindow('100', '4e9', { changed: 'hi', allowed: u16 }), huge);
  assert.deepEqual(checkWindow('100', '4e9', { changed: 'lo', allowed: u16 }), huge);
  // Float data (or a channel with its own chain): any finite window.
  assert.deepEqual(checkWindow('-1', '4e9', { changed: 'hi' }), { lo: -1, hi: 4e9 });
  assert.equal(checkWindow('', '4', { changed: 'lo', badLo: true }).which, 'lo');
});

test('a movie over time gives each time point an equal, ordered share of the frames', () => {
  assert.deepEqual(timeSteps(3, 3), [0, 1, 2]);
  assert.deepEqual(timeSteps(3, 7), [0, 0, 0, 1, 1, 2, 2]);
  const steps = timeSteps(5, 100);
  for (let t = 0; t < 5; t++) assert.equal(steps.filter((x) => x === t).length, 20);
  assert.ok(steps.every((x, i) => i === 0 || x >= steps[i - 1]), 'in order');
  assert.throws(() => timeSteps(1, 10), /one time point/);
  assert.throws(() => timeSteps(6, 4), /at least 6 frames/);
});
