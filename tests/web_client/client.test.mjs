// Browser tests of the web client: starts a real ivie-server on a loopback port, drives Debian's
// chromium through playwright-core, checks frames, edits, links and movies, and saves screenshots.
// Depends on: node (node:test), tests/web_client/node_modules/playwright-core, /usr/bin/chromium.
//
// node client.test.mjs --server BIN --port N (0: a free one) --data-root DIR --web-root DIR --shots DIR
// Exits 77 (CTest's SKIP_RETURN_CODE) when chromium or node_modules are missing.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) =>
  (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));
const CHROMIUM = process.env.IVIE_CHROMIUM || '/usr/bin/chromium';
const PW = path.join(here, 'node_modules', 'playwright-core', 'index.mjs');
for (const [what, file] of [['chromium', CHROMIUM], ['playwright-core (run deploy/install-deps.sh)', PW]]) {
  if (!fs.existsSync(file)) {
    console.log(`SKIP: ${what} not found at ${file}`);
    process.exit(77);
  }
}
for (const k of ['server', 'data-root', 'shots']) if (!args[k]) throw new Error(`--${k} is required`);
const { chromium } = await import(PW);
const shots = args.shots;
fs.mkdirSync(shots, { recursive: true });

// A free loopback port when none is given (CTest may run other servers at the same time).
async function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.on('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

let server;
let serverLog = '';
let context;
let base;

before(async () => {
  const port = Number(args.port) || (await freePort());
  base = `http://127.0.0.1:${port}`;
  const flags = ['--port', String(port), '--data-root', args['data-root'], '--quiet'];
  if (args['web-root']) flags.push('--web-root', args['web-root']);
  server = spawn(args.server, flags, { stdio: ['ignore', 'pipe', 'pipe'] });
  server.on('error', (e) => (serverLog += `cannot start ${args.server}: ${e.message}\n`));
  server.stdout.on('data', (d) => (serverLog += d));
  server.stderr.on('data', (d) => (serverLog += d));
  const deadline = Date.now() + 30000;
  for (;;) {
    if (server.exitCode !== null) throw new Error(`ivie-server exited (${server.exitCode}):\n${serverLog}`);
    try {
      if ((await fetch(`${base}/healthz`)).ok) break;
    } catch {
      // Not listening yet.
    }
    if (Date.now() > deadline) throw new Error(`ivie-server not ready in 30 s:\n${serverLog}`);
    await new Promise((r) => setTimeout(r, 100));
  }
  // A fresh profile and no network chatter: the machine has no internet.
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-chromium-'));
  context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1280, height: 800 },
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-quic'],
  });
});

after(async () => {
  await context?.close();
  server?.kill('SIGTERM');
});

// A page of the client with its console errors collected (any one fails the test using it).
async function open(url = `${base}/`) {
  const page = await context.newPage();
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  page.on('console', (m) => m.type() === 'error' && page.errors.push(m.text()));
  await page.goto(url);
  await page.waitForFunction(() => window.ivie?.viewer?.stats.stillFrames > 0, null, { timeout: 30000 });
  await page.evaluate(() => window.ivie.scheduler.idle());
  return page;
}

const stats = (page) => page.evaluate(() => ({ ...window.ivie.viewer.stats }));

// Waits for a still frame after the given count of still frames, and for the queue to drain.
async function nextStill(page, count) {
  await page.waitForFunction((n) => window.ivie.viewer.stats.stillFrames > n, count, { timeout: 30000 });
  await page.evaluate(() => window.ivie.scheduler.idle());
}

// The shown frame's pixels, summarised in the page: mean RGB over all pixels and over the
// foreground (pixels that differ from the corner, background, pixel by more than 24 levels
// summed over RGB: JPEG ringing on a flat background stays well below that), the foreground
// fraction, and the pixels themselves (RGB, downsampled 4x for speed).
async function pixels(page) {
  return page.evaluate(async () => {
    const img = document.getElementById('frame');
    await img.decode();
    const c = Object.assign(document.createElement('canvas'), { width: img.naturalWidth >> 2, height: img.naturalHeight >> 2 });
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0, c.width, c.height);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const mean = [0, 0, 0];
    const fgMean = [0, 0, 0];
    let fg = 0;
    const rgb = [];
    const mask = [];
    for (let i = 0; i < d.length; i += 4) {
      const isFg = Math.abs(d[i] - d[0]) + Math.abs(d[i + 1] - d[1]) + Math.abs(d[i + 2] - d[2]) > 24;
      for (let k = 0; k < 3; k++) {
        mean[k] += d[i + k];
        if (isFg) fgMean[k] += d[i + k];
      }
      fg += isFg;
      rgb.push(d[i], d[i + 1], d[i + 2]);
      mask.push(isFg);
    }
    const n = d.length / 4;
    return { w: img.naturalWidth, h: img.naturalHeight, mean: mean.map((m) => m / n),
      fgMean: fgMean.map((m) => m / (fg || 1)), differ: fg / n, rgb, mask };
  });
}

// Mean absolute difference per channel value (0..255) of two equally sized pixel sets, over all
// pixels or only over those in the foreground of either.
function meanAbsDiff(a, b, { foreground = false } = {}) {
  assert.equal(a.rgb.length, b.rgb.length, 'frames of different sizes');
  let s = 0;
  let n = 0;
  for (let i = 0; i < a.rgb.length; i++) {
    const px = Math.floor(i / 3);
    if (foreground && !a.mask[px] && !b.mask[px]) continue;
    s += Math.abs(a.rgb[i] - b.rgb[i]);
    n++;
  }
  return s / (n || 1);
}

// JPEG at quality 90 and the 4x downsampling leave well under 2 levels of mean difference
// between two encodings of the same image; a real change of the image moves it far more.
const SAME = 2;

let shared; // the first page, kept for the link test

test('the page loads the demo volume and shows a non-blank still frame', async () => {
  const page = await open();
  shared = page;
  const p = await pixels(page);
  await page.screenshot({ path: path.join(shots, '01-loaded.png') });
  const [w, h] = await page.evaluate(() => window.ivie.viewer.size());
  assert.deepEqual([p.w, p.h], [w, h], 'the frame is rendered at the view size in device pixels');
  assert.equal(await page.evaluate(() => window.ivie.scene.volume.path), 'demo');
  // The demo volume covers a good part of the default view: at least 2% of pixels differ from
  // the background (a blank or failed frame has none).
  assert.ok(p.differ > 0.02, `only ${(p.differ * 100).toFixed(2)}% of the pixels are not background`);
  assert.match(await page.textContent('#ov-slices'), /^\d+$/, 'the overlay shows the slices used');
  assert.deepEqual(page.errors, []);
});

test('a drag asks for motion frames, one at a time, then a still frame', async () => {
  const page = shared;
  let inFlight = 0;
  let maxInFlight = 0;
  const kinds = [];
  const isFrame = (r) => /\/frame\?/.test(r.url());
  const onRequest = (r) => {
    if (!isFrame(r)) return;
    inFlight++;
    maxInFlight = Math.max(maxInFlight, inFlight);
    kinds.push(new URL(r.url()).searchParams.get('motion'));
  };
  const onDone = (r) => isFrame(r) && inFlight--;
  page.on('request', onRequest);
  page.on('requestfinished', onDone);
  page.on('requestfailed', onDone);
  const before = await stats(page);
  const restMs = await page.evaluate(() => window.ivie.scheduler.restMs);
  const eye0 = await page.evaluate(() => window.ivie.scene.camera.eye);
  const box = await page.locator('#viewer').boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  // 30 moves 25 ms apart: a drag of 0.75 s, longer than a motion frame takes on this machine.
  // A pause of restMs between moves (a loaded machine can stall the test) rightly asks for a
  // still frame: count them, so that a still during the drag is only allowed after one.
  let pauses = 0;
  let last = Date.now();
  for (let i = 1; i <= 30; i++) {
    await page.mouse.move(cx + i * 8, cy + i * 3);
    if (Date.now() - last >= restMs) pauses++;
    last = Date.now();
    await page.waitForTimeout(25);
  }
  const stillsDuring = kinds.filter((k) => k === '0').length;
  const during = await stats(page);
  await page.screenshot({ path: path.join(shots, '02-dragging.png') });
  await page.mouse.up();
  await nextStill(page, before.stillFrames);
  page.off('request', onRequest);
  page.off('requestfinished', onDone);
  page.off('requestfailed', onDone);
  assert.ok(during.motionFrames > before.motionFrames, 'motion frames arrived during the drag');
  assert.ok(stillsDuring <= pauses, `${stillsDuring} still requests during the drag, ${pauses} pauses`);
  assert.equal(maxInFlight, 1, 'at most one frame request in flight');
  assert.ok(kinds.includes('1'), 'motion=1 was asked');
  assert.equal(kinds[kinds.length - 1], '0', 'the last request is a still frame');
  assert.equal(await page.getAttribute('#frame', 'data-kind'), 'still');
  const eye1 = await page.evaluate(() => window.ivie.scene.camera.eye);
  assert.notDeepEqual(eye1, eye0, 'the camera turned');
  // The server holds the same camera as the client (the last PATCH reached it).
  const held = await page.evaluate(async () => (await fetch(`/api/v1/sessions/${window.ivie.sessionId}`)).json());
  held.camera.eye.forEach((x, i) => assert.ok(Math.abs(x - eye1[i]) < 1e-6 * Math.max(1, Math.abs(x)), 'server camera eye'));
  await page.screenshot({ path: path.join(shots, '03-rotated.png') });
});

test('a colour-map preset changes the image colours', async () => {
  const page = shared;
  const grey = await pixels(page);
  // The grey preset maps to r = g = b: red and blue agree up to JPEG chroma error (a few levels).
  assert.ok(Math.abs(grey.fgMean[0] - grey.fgMean[2]) < 4, `grey frame is not grey: ${grey.fgMean}`);
  const n = (await stats(page)).stillFrames;
  await page.selectOption('#preset-select', 'fire');
  await nextStill(page, n);
  const fire = await pixels(page);
  await page.screenshot({ path: path.join(shots, '04-fire.png') });
  // "fire" runs black, red, orange, white: the structure turns far more red than blue.
  assert.ok(fire.fgMean[0] > 1.5 * fire.fgMean[2] + 10, `fire frame not red: ${fire.fgMean}`);
  assert.ok(meanAbsDiff(grey, fire, { foreground: true }) > 4 * SAME, 'the image changed');
  const map = await page.evaluate(() => window.ivie.scene.transfer.colormap);
  assert.ok(map.length >= 4, 'the preset added its colour stops');
});

test('adding a Gaussian stage shows in the chain and changes the frame', async () => {
  const page = shared;
  const sharp = await pixels(page);
  const n = (await stats(page)).stillFrames;
  await page.selectOption('#op-select', 'gaussian');
  await page.click('#op-add');
  await page.locator('#chain-list li[data-op="gaussian"]').waitFor();
  // Blur strongly (sigma 2 voxels) so that the change is far beyond JPEG noise.
  const sigma = page.locator('#chain-list li[data-op="gaussian"] input[type=number]').first();
  await sigma.fill('2');
  await sigma.dispatchEvent('change');
  await nextStill(page, n);
  await page.waitForFunction(() => window.ivie.scene.transfer.chain[0]?.sigma?.[0] === 2);
  await nextStill(page, n + 1);
  const blurred = await pixels(page);
  await page.screenshot({ path: path.join(shots, '05-gaussian.png') });
  const chain = await page.evaluate(() => window.ivie.scene.transfer.chain);
  assert.deepEqual(chain.map((s) => s.op), ['gaussian']);
  const held = await page.evaluate(async () => (await fetch(`/api/v1/sessions/${window.ivie.sessionId}`)).json());
  assert.deepEqual(held.transfer.chain.map((s) => s.op), ['gaussian'], 'the server holds the chain');
  const change = meanAbsDiff(sharp, blurred, { foreground: true });
  assert.ok(change > 4 * SAME, `the frame changed by only ${change.toFixed(2)} levels on the structure`);
  assert.deepEqual(page.errors, []);
});

test('an invalid value shows the server’s error beside its control', async () => {
  const page = shared;
  await page.fill('#iso-values', '1e999');
  await page.dispatchEvent('#iso-values', 'change');
  const msg = page.locator('[data-field="render.iso"] .field-error');
  await msg.waitFor({ timeout: 10000 });
  assert.match(await msg.textContent(), /render\.iso/);
  await page.screenshot({ path: path.join(shots, '06-error.png') });
  // A valid value clears it.
  await page.fill('#iso-values', '');
  await page.dispatchEvent('#iso-values', 'change');
  await msg.waitFor({ state: 'detached', timeout: 10000 });
  // The browser logs the rejected request as a console error: expected here.
  page.errors = page.errors.filter((e) => !/status of 4\d\d/.test(e));
});

test('a link with the scene restores it in a new page', async () => {
  const page = shared;
  await page.evaluate(() => window.ivie.scheduler.idle());
  await page.waitForTimeout(100); // the URL follows a change after 50 ms
  const url = page.url();
  assert.match(url, /#scene=/);
  const want = await page.evaluate(() => window.ivie.scene);
  const first = await pixels(page);
  const copy = await open(url);
  await copy.evaluate(() => window.ivie.scheduler.idle());
  const got = await copy.evaluate(() => window.ivie.scene);
  for (const k of ['volume', 'camera', 'transfer', 'render']) assert.deepEqual(got[k], want[k], `scene.${k}`);
  assert.equal(await copy.locator('#chain-list li[data-op="gaussian"]').count(), 1, 'the chain editor shows the stage');
  const second = await pixels(copy);
  await copy.screenshot({ path: path.join(shots, '07-restored.png') });
  // Same scene, same size, a deterministic renderer: the same image up to JPEG noise.
  const diff = meanAbsDiff(first, second, { foreground: true });
  assert.ok(diff < SAME, `the restored frame differs by ${diff.toFixed(2)} levels`);
  assert.deepEqual(copy.errors, []);
  await copy.close();
});

// Reads a download link's blob in the page as bytes.
async function downloadBytes(page, selector) {
  return page.evaluate(async (sel) => {
    const a = document.querySelector(sel);
    return Array.from(new Uint8Array(await (await fetch(a.href)).arrayBuffer()));
  }, selector);
}

test('a snapshot is a PNG of the chosen size', async () => {
  const page = shared;
  await page.locator('summary', { hasText: 'Snapshot and movie' }).click();
  await page.fill('#snap-w', '96');
  await page.fill('#snap-h', '64');
  const links = await page.locator('#downloads a').count();
  await page.click('#snapshot');
  await page.waitForFunction((n) => document.querySelectorAll('#downloads a').length > n, links);
  const bytes = await downloadBytes(page, '#downloads a');
  const be32 = (o) => (bytes[o] << 24) | (bytes[o + 1] << 16) | (bytes[o + 2] << 8) | bytes[o + 3];
  assert.deepEqual(bytes.slice(1, 4), [0x50, 0x4e, 0x47], 'PNG signature');
  assert.deepEqual([be32(16), be32(20)], [96, 64], 'IHDR width and height');
});

test('a short orbit movie is recorded as WebM and as a ZIP of PNG frames', async () => {
  const page = shared;
  await page.fill('#snap-w', '64');
  await page.fill('#snap-h', '64');
  await page.fill('#movie-frames', '4');
  await page.fill('#movie-fps', '10');
  for (const format of ['webm', 'zip']) {
    await page.selectOption('#movie-format', format);
    const links = await page.locator('#downloads a').count();
    await page.click('#movie-make');
    await page.waitForFunction((n) => document.querySelectorAll('#downloads a').length > n, links, { timeout: 60000 });
    const bytes = await downloadBytes(page, '#downloads a');
    assert.equal(await page.locator('#movie-progress').evaluate((p) => p.value), 1, 'progress reached the end');
    if (format === 'webm') {
      assert.deepEqual(bytes.slice(0, 4), [0x1a, 0x45, 0xdf, 0xa3], 'EBML (WebM) header');
      // The browser's own decoder is the independent reader: it must find a 64x64 video track.
      const size = await page.evaluate(async () => {
        const v = document.createElement('video');
        v.muted = true;
        v.src = document.querySelector('#downloads a').href;
        await new Promise((resolve, reject) => {
          v.onloadeddata = resolve;
          v.onerror = () => reject(new Error(`video error ${v.error && v.error.code}`));
        });
        return [v.videoWidth, v.videoHeight];
      });
      assert.deepEqual(size, [64, 64], `a decodable 64x64 video (${bytes.length} bytes)`);
    } else {
      // Four local file headers "PK\3\4", each holding a 64x64 PNG.
      const le32 = (o) => bytes[o] | (bytes[o + 1] << 8) | (bytes[o + 2] << 16) | (bytes[o + 3] << 24);
      const le16 = (o) => bytes[o] | (bytes[o + 1] << 8);
      let o = 0;
      const sizes = [];
      while (le32(o) === 0x04034b50) {
        const size = le32(o + 18);
        const data = o + 30 + le16(o + 26);
        const be32 = (q) => (bytes[q] << 24) | (bytes[q + 1] << 16) | (bytes[q + 2] << 8) | bytes[q + 3];
        sizes.push([be32(data + 16), be32(data + 20)]);
        o = data + size;
      }
      assert.deepEqual(sizes, [[64, 64], [64, 64], [64, 64], [64, 64]]);
    }
  }
  await page.screenshot({ path: path.join(shots, '08-movie.png') });
  assert.deepEqual(page.errors, []);
});
