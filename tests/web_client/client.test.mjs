// Browser tests of the web client: starts a real ivie-server on a loopback port with a fresh
// data root (uploads go there), drives Debian's chromium through playwright-core, checks frames,
// edits, refused values, undo, upload, links and movies, and saves screenshots.
// Depends on: node (node:test), tests/web_client/node_modules/playwright-core, /usr/bin/chromium.
//
// node client.test.mjs --server BIN --port N (0: a free one) --web-root DIR --shots DIR
// Exits 77 (CTest's SKIP_RETURN_CODE) when chromium or node_modules are missing.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before, beforeEach, test } from 'node:test';
import assert from 'node:assert/strict';
import { args, finish, freePort, launchBrowser, newPage, shots, startServer } from './harness.mjs';

let server;
let context;
let base;
// The server's data root: empty but for what the upload test sends (the demo volume is built in).
const dataRoot = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-web-data-'));

before(async () => {
  const port = Number(args.port) || (await freePort());
  base = `http://127.0.0.1:${port}`;
  // IVIE_SERVER_LOG=FILE keeps the server's request log there (for slow or failing runs).
  // --max-frame-ms: the GL methods now stop at the frame limit too, and a lit still or an
  // iso-surface on a 2-core machine shared with ctest -j2 took over 10 s; these tests check the
  // page (which waits 30 s for a still), the limit has its own (tests/server/test_render.cpp).
  const flags = ['--port', String(port), '--data-root', dataRoot, '--upload-quota', '64M',
    '--max-frame-ms', '30000'];
  if (!process.env.IVIE_SERVER_LOG) flags.push('--quiet');
  const stamp = (d) => String(d).replace(/^(?=.)/gm, () => `${(performance.now() / 1000).toFixed(2)} `);
  server = await startServer(base, flags, stamp);
  // "auto" (the page's default method) calibrates once per build folder beside the server, which
  // serves provisional frames meanwhile: the tests compare frames, so they start once it is ready.
  const calibrated = Date.now() + 180000;
  for (;;) {
    const state = (await (await fetch(`${base}/healthz`)).json()).auto?.state;
    if (state !== 'measuring') break;
    if (Date.now() > calibrated) throw new Error(`auto's calibration not done in 180 s:\n${server.log()}`);
    await new Promise((r) => setTimeout(r, 250));
  }
  context = await launchBrowser();
});

after(() => finish(context, server, dataRoot));

// A page of the client, its first still frame shown (console errors fail the test using it).
async function open(url = `${base}/`) {
  const page = await newPage(context);
  await page.goto(url);
  await page.waitForFunction(() => window.ivie?.viewer?.stats.stillFrames > 0, null, { timeout: 30000 });
  await page.evaluate(() => window.ivie.settled());
  return page;
}

// Each test's start on the server log's clock (IVIE_SERVER_LOG).
beforeEach((t) => server.note(`${(performance.now() / 1000).toFixed(2)} ---- ${t.name}\n`));

const stats = (page) => page.evaluate(() => ({ ...window.ivie.viewer.stats }));

// Waits for a still frame after the given count of still frames, and for the page to settle.
async function nextStill(page, count) {
  await page.waitForFunction((n) => window.ivie.viewer.stats.stillFrames > n, count, { timeout: 30000 });
  await page.evaluate(() => window.ivie.settled());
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

let shared; // the first page: every test but the link test continues on it

// A drag across the view from its centre by (dx, dy) CSS pixels in `steps` moves 25 ms apart.
async function drag(page, dx, dy, steps = 12) {
  const box = await page.locator('#viewer').boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  for (let i = 1; i <= steps; i++) {
    await page.mouse.move(cx + (i * dx) / steps, cy + (i * dy) / steps);
    await page.waitForTimeout(25);
  }
  await page.mouse.up();
}

// The session's scene as the server holds it.
const held = (page) => page.evaluate(async () => (await fetch(`/api/v1/sessions/${window.ivie.sessionId}`)).json());

// The text of the message shown beside the control holding `field` (waits for one).
async function messageAt(page, field) {
  const m = page.locator(`[data-field="${field}"] > .field-error`);
  await m.waitFor({ timeout: 10000 });
  return m.textContent();
}

// The browser logs each refused request as a console error: expected where a test sends one.
const withoutRefusals = (errors) => errors.filter((e) => !/status of 4\d\d/.test(e));

test('the page loads the demo volume, offers every method in plain words and shows its help', async () => {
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
  const health = await page.evaluate(() => window.ivie.health);
  const options = await page.locator('#method-select option').evaluateAll((os) => os.map((o) => [o.value, o.textContent]));
  assert.deepEqual(options.map(([v]) => v).sort(), [...health.methods].sort(), 'every method of /healthz');
  assert.equal(await page.inputValue('#method-select'), 'auto', 'auto is the default');
  if (/llvmpipe|softpipe|software/i.test(health.gl_renderer)) {
    const words = options.map(([, t]) => t).join(' ') + (await page.textContent('#method-about'));
    assert.doesNotMatch(words, /GPU/, `"GPU" offered on ${health.gl_renderer}`);
  }
  assert.ok(await page.isVisible('#help-line'), 'a visible help line');
  await page.focus('#viewer');
  await page.keyboard.press('?');
  assert.ok(await page.isVisible('#help'), '? opens the help');
  await page.screenshot({ path: path.join(shots, '02-help.png') });
  await page.keyboard.press('?');
  assert.ok(await page.isHidden('#help'), '? closes it again');
  assert.deepEqual(page.errors, []);
});

// Fractions of the frame's pixels that are clearly green (channel 0 of the demo) and clearly
// magenta (channel 1): each colour leads the others by more than 40 levels, far beyond JPEG
// chroma error on a dark background, which a grey or single-colour frame never reaches.
function hues(p) {
  let green = 0;
  let magenta = 0;
  for (let i = 0; i < p.rgb.length; i += 3) {
    const [r, g, b] = [p.rgb[i], p.rgb[i + 1], p.rgb[i + 2]];
    if (g > r + 40 && g > b + 40) green++;
    if (r > g + 40 && b > g + 40) magenta++;
  }
  const n = p.rgb.length / 3;
  return { green: green / n, magenta: magenta / n };
}

// The scene patch a request carries (a PATCH, or a POST .../frame with a body), else null.
function patchOf(r) {
  const frame = r.method() === 'POST' && /\/frame\?/.test(r.url());
  return (r.method() === 'PATCH' || frame) && r.postData() ? JSON.parse(r.postData()) : null;
}

// The scene patches the page sends while `fn` runs.
async function patchesDuring(page, fn) {
  const bodies = [];
  const onRequest = (r) => patchOf(r) && bodies.push(patchOf(r));
  page.on('request', onRequest);
  await fn();
  await page.evaluate(() => window.ivie.settled());
  page.off('request', onRequest);
  return bodies;
}

// Runs `fn`, then waits for the still frame it asks for and returns the frame's pixels.
async function afterStill(page, fn) {
  const n = (await stats(page)).stillFrames;
  await fn();
  await nextStill(page, n);
  return pixels(page);
}

test('the two-channel demo opens as a green / magenta composite; channel edits send only channels', async () => {
  const page = shared;
  const p = await pixels(page);
  const h = hues(p);
  // The demo's nucleus (channel 0) and fibres (channel 1) each cover well over 0.5% of the view.
  assert.ok(h.green > 0.005 && h.magenta > 0.005, `green ${h.green}, magenta ${h.magenta}`);
  const held0 = await held(page);
  assert.equal(held0.channels.length, 2, 'the server chose two channels');
  assert.ok(await page.isVisible('#channel-list li[data-channel="1"]'), 'a row per channel');
  assert.ok(await page.isHidden('#tf-panel'), 'no single-channel transfer editor in the composite');
  // Channel 1's window moved: its colour stays magenta, only `channels` is sent.
  let after;
  const bodies = await patchesDuring(page, async () => {
    after = await afterStill(page, async () => {
      await page.fill('#channel-list li[data-channel="1"] .ch-hi', '600');
      await page.dispatchEvent('#channel-list li[data-channel="1"] .ch-hi', 'change');
    });
  });
  assert.ok(bodies.length > 0 && bodies.every((b) => Object.keys(b).join() === 'channels'), JSON.stringify(bodies));
  const map = (await held(page)).channels[1].colormap;
  assert.deepEqual(map.at(-1).slice(0, 4), [600, ...held0.channels[1].colormap.at(-1).slice(1, 4)], 'high end at 600, same colour');
  assert.equal(map.length, held0.channels[1].colormap.length, 'the curve keeps its points (its shape)');
  assert.ok(hues(after).magenta > h.magenta, 'a narrower window: brighter fibres');
  // Channel 0 hidden: no green left.
  const hidden = await afterStill(page, () => page.uncheck('#channel-list li[data-channel="0"] input[type=checkbox]'));
  await page.screenshot({ path: path.join(shots, '01b-channel0-hidden.png') });
  assert.ok(hues(hidden).green < 0.1 * h.green, `green left: ${hues(hidden).green}`);
  await afterStill(page, () => page.check('#channel-list li[data-channel="0"] input[type=checkbox]'));
  assert.deepEqual(page.errors, []);
});

test('a channel contrast error blames the field typed in, keeps both fields wide and clears once corrected', async () => {
  const page = shared;
  const row = '#channel-list li[data-channel="0"]';
  const field = 'channels[0].colormap';
  const message = () => page.locator(`${row} > .field-error`);
  const type = async (which, value) => {
    await page.fill(`${row} .ch-${which}`, value);
    await page.dispatchEvent(`${row} .ch-${which}`, 'change');
  };
  const widths = () => page.locator(`${row} input[type=number]`).evaluateAll((is) => is.map((i) => i.getBoundingClientRect().width));
  const red = () => page.locator(`${row} input[type=number]`).evaluateAll((is) => is.map((i) => getComputedStyle(i).borderTopColor));
  const wide = await widths();
  const plain = await red();
  const before = JSON.stringify((await held(page)).channels);
  const lo = Number(await page.inputValue(`${row} .ch-lo`));
  const hi = Number(await page.inputValue(`${row} .ch-hi`));
  const bodies = await patchesDuring(page, async () => {
    // Low typed above high: the message is about low, in low's words, and only low turns red.
    await type('lo', String(hi + 1000));
    assert.equal(await message().textContent(), `Contrast low must be less than contrast high, ${hi} (not ${hi + 1000}).`);
    const [loRed, hiRed] = await red();
    assert.notEqual(loRed, plain[0], 'low is marked');
    assert.equal(hiRed, plain[1], 'high is not marked');
    // The message takes its own line: the fields keep their width (they shrank to ~38 px).
    assert.deepEqual(await widths(), wide, 'the fields keep their width beside a message');
    await page.locator(`${row} .ch-lo`).blur(); // the focus ring would hide the border
    await page.locator(row).screenshot({ path: path.join(shots, '01a-channel-contrast-error.png') });
    // 4e9 on a 16-bit channel: refused, naming the values it may take; low put back, high is
    // still the one at fault.
    await type('hi', '4e9');
    const huge = 'Contrast high must be between 0 and 65535 (not 4.00e+9). This channel holds 16-bit values.';
    assert.equal(await message().textContent(), huge);
    await type('lo', String(lo));
    assert.equal(await message().textContent(), huge);
    const [loRed2, hiRed2] = await red();
    assert.deepEqual([loRed2 === plain[0], hiRed2 === plain[1]], [true, false], 'only high is marked now');
  });
  assert.deepEqual(bodies, [], 'nothing refused was sent');
  assert.equal(JSON.stringify((await held(page)).channels), before);
  // Corrected: the message and the red borders go, and the window is sent.
  await afterStill(page, () => type('hi', String(hi)));
  await message().waitFor({ state: 'detached' });
  assert.equal(await page.locator(`${row}.has-error`).count(), 0, 'the row is no longer marked');
  assert.deepEqual(await red(), plain, 'no red border left');
  const map = (await held(page)).channels[0].colormap;
  // The fields show 6 significant digits: the window sent back is the first one to 1e-5.
  assert.ok(Math.abs(map[0][0] - lo) <= 1e-5 * hi && Math.abs(map.at(-1)[0] - hi) <= 1e-5 * hi, JSON.stringify(map));
  assert.deepEqual(page.errors, []);
});

test('lighting, scale bar, clip box and a one-click iso-surface reach the server and the frame', async () => {
  const page = shared;
  const plain = await pixels(page);
  const lit = await afterStill(page, () => page.check('#shading'));
  assert.deepEqual(Object.keys((await held(page)).render.shading).sort(), ['ambient', 'diffuse', 'shininess', 'specular']);
  assert.ok(meanAbsDiff(plain, lit, { foreground: true }) > 2 * SAME, 'lighting changed the frame');
  const bar = await afterStill(page, () => page.check('#ov-scale-bar'));
  assert.equal((await held(page)).image.scale_bar, true);
  assert.ok(meanAbsDiff(lit, bar) > 0, 'the scale bar is drawn');
  await page.locator('summary', { hasText: 'Clipping' }).click();
  await afterStill(page, () => page.check('#clip-on'));
  const box = await page.evaluate(() => window.ivie.box);
  const clipped = await afterStill(page, async () => {
    await page.locator('#clip-x-max').fill(String(box.hi[0] / 2));
    await page.dispatchEvent('#clip-x-max', 'change');
  });
  await page.screenshot({ path: path.join(shots, '01c-lit-clipped.png') });
  const heldBox = (await held(page)).clip.box;
  assert.ok(Math.abs(heldBox[1][0] - box.hi[0] / 2) < box.hi[0] / 50, `clip box ${JSON.stringify(heldBox)}`);
  // Half the box clipped away: the picture changes far beyond JPEG noise and keeps structure.
  const cut = meanAbsDiff(bar, clipped, { foreground: true });
  assert.ok(cut > 4 * SAME && clipped.differ > 0.02, `clipping changed the frame by ${cut.toFixed(2)} levels`);
  await afterStill(page, () => page.uncheck('#clip-on'));
  assert.equal((await held(page)).clip.box, null);
  // The boundary histogram's first proposal as a surface, one click.
  await page.locator('summary', { hasText: 'Boundaries' }).click();
  await page.click('#bh-refresh');
  await page.locator('#iso-buttons button').first().waitFor({ timeout: 30000 });
  const iso = await afterStill(page, () => page.locator('#iso-buttons button').first().click());
  await page.screenshot({ path: path.join(shots, '01d-isosurface.png') });
  const r = (await held(page)).render;
  assert.equal(r.mode, 'isosurface');
  assert.equal(r.iso.length, 1);
  assert.ok(iso.differ > 0.02, `the surface covers only ${(iso.differ * 100).toFixed(2)}% of the view`);
  // Shift-click adds a second proposal: two surfaces, the outer one translucent.
  if ((await page.locator('#iso-buttons button').count()) > 1) {
    await afterStill(page, () => page.locator('#iso-buttons button').nth(1).click({ modifiers: ['Shift'] }));
    await page.screenshot({ path: path.join(shots, '01d-isosurfaces-two.png') });
    const two = (await held(page)).render.iso;
    assert.equal(two.length, 2, JSON.stringify(two));
    // The higher value opaque, the lower (outer) one translucent; the first keeps its colour.
    const [lo, hi] = two[0].value < two[1].value ? [two[0], two[1]] : [two[1], two[0]];
    assert.deepEqual([lo.opacity, hi.opacity], [0.35, 1]);
    assert.deepEqual(two[0].color, r.iso[0].color, 'the first surface keeps its colour');
  }
  // Back to the plain composite; channel 0 alone, the composite again (the same channels), then
  // channel 0 alone for the transfer-function tests below.
  const composite = (await held(page)).channels;
  await afterStill(page, async () => {
    await page.selectOption('#mode-select', 'composite');
    await page.uncheck('#shading');
    await page.uncheck('#ov-scale-bar');
    await page.selectOption('#channel-select', '0');
  });
  assert.deepEqual((await held(page)).channels, [], 'one channel: no composite');
  assert.ok(await page.isVisible('#tf-panel'), 'the transfer editor is back');
  await afterStill(page, () => page.selectOption('#channel-select', 'all'));
  assert.deepEqual((await held(page)).channels, composite, '"all" brings back the composite as it was');
  await afterStill(page, () => page.selectOption('#channel-select', '0'));
  assert.equal((await held(page)).volume.channel, 0);
  assert.deepEqual(page.errors, []);
});

test('the slice views show XY, XZ and YZ; a click in one moves the other two planes', async () => {
  const page = shared;
  await page.waitForFunction(() => [...document.querySelectorAll('.slice-view img')].every((i) => i.complete && i.naturalWidth > 0));
  await page.evaluate(() => window.ivie.settled());
  const srcs = () => page.locator('.slice-view img').evaluateAll((is) => is.map((i) => i.src));
  const before = await srcs();
  const cursor0 = await page.evaluate(() => window.ivie.slices.cursor);
  const dims = await page.evaluate(() => window.ivie.slices.dims);
  // A click at a quarter of the XY view's width and height: x = nx/4, y = 3 ny/4 (+y is up).
  const box = await page.locator('.slice-view[data-axis="z"] img').boundingBox();
  await page.mouse.click(box.x + box.width / 4, box.y + box.height / 4);
  await page.evaluate(() => window.ivie.slices.pending);
  const cursor = await page.evaluate(() => window.ivie.slices.cursor);
  // One voxel of slack each way: the click lands inside a voxel cell near the quarter mark.
  assert.ok(Math.abs(cursor[0] - dims[0] / 4) <= 1 && Math.abs(cursor[1] - (3 * dims[1]) / 4) <= 1, `cursor ${cursor}`);
  assert.equal(cursor[2], cursor0[2], 'the XY plane itself stays');
  const after = await srcs();
  assert.equal(after[0], before[0], 'XY not fetched again');
  assert.ok(after[1] !== before[1] && after[2] !== before[2], 'XZ and YZ moved to the new cursor');
  await page.locator('#slice-views').screenshot({ path: path.join(shots, '01e-slices.png') });
  assert.deepEqual(page.errors, []);
});

test('a drag asks for motion frames, at most two in flight, then a still frame', async () => {
  const page = shared;
  let inFlight = 0;
  let maxInFlight = 0;
  const kinds = [];
  let patches = 0;       // PATCHes during the drag
  let motionPosts = 0;   // motion frames that carried their camera (one round trip)
  let renderSize = 0;    // motion frames asked at their render size (the <img> scales them up)
  const isFrame = (r) => /\/frame\?/.test(r.url());
  const onRequest = (r) => {
    if (r.method() === 'PATCH') patches++;
    if (!isFrame(r)) return;
    inFlight++;
    maxInFlight = Math.max(maxInFlight, inFlight);
    const q = new URL(r.url()).searchParams;
    const motion = q.get('motion');
    kinds.push(motion);
    if (motion === '1' && r.method() === 'POST' && patchOf(r)?.camera) motionPosts++;
    if (motion === '1' && q.get('upscale') === '0') renderSize++;
  };
  const onDone = (r) => isFrame(r) && inFlight--;
  page.on('request', onRequest);
  page.on('requestfinished', onDone);
  page.on('requestfailed', onDone);
  const before = await stats(page);
  const eye0 = await page.evaluate(() => window.ivie.scene.camera.eye);
  // 30 moves 25 ms apart: a drag of 0.75 s, longer than a motion frame takes on this machine.
  await drag(page, 240, 90, 30);
  // Settled: the still frame asked 150 ms after the last move has arrived (a still during the
  // drag, after a stall of the loaded machine, does not end the wait).
  await nextStill(page, before.stillFrames);
  page.off('request', onRequest);
  page.off('requestfinished', onDone);
  page.off('requestfailed', onDone);
  const after = await stats(page);
  assert.ok(after.motionFrames > before.motionFrames, 'motion frames arrived during the drag');
  // Two: one rendering and one waiting on the server (frames.js MAX_IN_FLIGHT).
  assert.ok(maxInFlight <= 2, `${maxInFlight} frame requests in flight at once`);
  console.log(`# drag: ${after.motionFrames - before.motionFrames} motion frames, at most ${maxInFlight} requests in flight`);
  assert.ok(kinds.includes('1'), 'motion=1 was asked');
  assert.equal(patches, 0, 'no separate PATCH: each view travelled with its frame');
  assert.equal(motionPosts, kinds.filter((k) => k === '1').length, 'every motion frame was one POST with its camera');
  assert.equal(renderSize, motionPosts, 'every motion frame was asked at its render size (upscale=0)');
  assert.equal(kinds[kinds.length - 1], '0', 'the last request is a still frame');
  assert.equal(await page.getAttribute('#frame', 'data-kind'), 'still');
  const eye1 = await page.evaluate(() => window.ivie.scene.camera.eye);
  assert.notDeepEqual(eye1, eye0, 'the camera turned');
  // The server holds the same camera as the client (the last patch reached it).
  const h = await held(page);
  h.camera.eye.forEach((x, i) => assert.ok(Math.abs(x - eye1[i]) < 1e-6 * Math.max(1, Math.abs(x)), 'server camera eye'));
  await page.screenshot({ path: path.join(shots, '03-rotated.png') });
});

test('a slow still comes progressively: a fast frame of the new view at once, then its refined still', async () => {
  const page = shared;
  // 60 frames/s: a 17 ms motion budget, so any still over 33 ms is slow enough to come
  // progressively (a still at this size takes hundreds of ms on llvmpipe).
  await page.fill('#smooth-num', '60');
  await page.dispatchEvent('#smooth-num', 'change');
  await page.waitForFunction(() => window.ivie.scene.session?.motion_budget_ms === 17);
  await page.evaluate(() => window.ivie.settled());
  const asked = [];
  const onRequest = (r) => {
    if (/\/frame\?/.test(r.url())) asked.push(new URL(r.url()).searchParams.get('progressive'));
  };
  page.on('request', onRequest);
  await page.evaluate(() => {
    const v = window.ivie.viewer;
    window.shownFrames = [];
    v.showFrame = v.show;
    v.show = (f, motion) => {
      window.shownFrames.push({ refining: f.refining, motion, version: f.sceneVersion });
      v.showFrame(f, motion);
    };
  });
  const before = await stats(page);
  await drag(page, -160, 40, 12);
  await nextStill(page, before.stillFrames);
  page.off('request', onRequest);
  const shown = await page.evaluate(() => {
    const v = window.ivie.viewer;
    v.show = v.showFrame;
    delete v.showFrame;
    return window.shownFrames;
  });
  const last = shown[shown.length - 1];
  assert.equal(last.motion, false, 'the last frame shown is a still');
  const fast = shown.findLast((f) => f.refining);
  assert.ok(fast, `a fast frame came before the still: ${JSON.stringify(shown.slice(-3))}`);
  assert.equal(fast.version, last.version, 'the fast frame and the refined still show the same view');
  assert.ok(shown.indexOf(fast) < shown.length - 1, 'the fast frame came first');
  assert.ok(asked.includes('1'), 'the still was asked for progressively');
  assert.equal(asked[asked.length - 1], null, 'the refined still was asked for plainly (it joins its render)');
  assert.equal(await page.getAttribute('#frame', 'data-kind'), 'still');
  await page.fill('#smooth-num', '30');
  await page.dispatchEvent('#smooth-num', 'change');
  await page.evaluate(() => window.ivie.settled());
});

test('a session its server lost is opened again from the scene the page holds, and the view goes on', async () => {
  const page = shared;
  const before = await page.evaluate(() => window.ivie.sessionId);
  // The next frame request is answered as nginx's error page for a dead server answers
  // (deploy/nginx/ivie.conf, docs/deploy.md: 502 session_lost).
  let lost = 0;
  const frames = /\/api\/v1\/sessions\/[0-9a-f]+\/frame/;
  const handler = (route) =>
    lost++ === 0
      ? route.fulfill({ status: 502, contentType: 'application/json', body: JSON.stringify({ error: { code: 'session_lost', field: 'id', message: 'the server that held this session is gone' } }) })
      : route.continue();
  await page.route(frames, handler);
  const n = (await stats(page)).stillFrames;
  await drag(page, 80, 0);
  await nextStill(page, n);
  await page.unroute(frames, handler);
  assert.ok(lost > 0, 'a frame request was answered session_lost');
  const after = await page.evaluate(() => window.ivie.sessionId);
  assert.notEqual(after, before, 'a new session');
  // The new session holds the page's scene: the camera the drag left and the same channels.
  const h = await held(page);
  const eye = await page.evaluate(() => window.ivie.scene.camera.eye);
  h.camera.eye.forEach((x, i) => assert.ok(Math.abs(x - eye[i]) < 1e-6 * Math.max(1, Math.abs(x)), 'server camera eye'));
  assert.deepEqual(h.channels, await page.evaluate(() => window.ivie.scene.channels));
  page.errors = page.errors.filter((e) => !/status of 502/.test(e));
  assert.deepEqual(page.errors, []);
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

test('the still accuracy reaches the server: a draft still draws fewer slices and says its estimate', async () => {
  const page = shared;
  const slicesAt = async (db) => {
    const n = (await stats(page)).stillFrames;
    await page.selectOption('#target-db', String(db));
    await nextStill(page, n);
    await page.evaluate(() => window.ivie.settled());
    assert.equal(await page.evaluate(() => window.ivie.scene.render.target_db), db);
    const shown = await page.locator('#ov-db').textContent();
    assert.match(shown, /^\d+ dB$/, `the overlay shows the estimate: ${shown}`);
    assert.ok(Number.parseInt(shown, 10) >= db - 1, `estimate ${shown} meets ${db} dB`);
    return Number(await page.locator('#ov-slices').textContent());
  };
  const fine = await slicesAt(50);
  const draft = await slicesAt(30);
  assert.ok(draft < fine, `a 30 dB still draws fewer slices (${draft}) than a 50 dB one (${fine})`);
  await slicesAt(40);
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
  await page.waitForFunction(() => window.ivie.scene.transfer.chain[0]?.sigma?.[0] === 2);
  await nextStill(page, n);
  await page.evaluate(() => window.ivie.settled());
  const blurred = await pixels(page);
  await page.screenshot({ path: path.join(shots, '05-gaussian.png') });
  const chain = await page.evaluate(() => window.ivie.scene.transfer.chain);
  assert.deepEqual(chain.map((s) => s.op), ['gaussian']);
  assert.deepEqual((await held(page)).transfer.chain.map((s) => s.op), ['gaussian'], 'the server holds the chain');
  const change = meanAbsDiff(sharp, blurred, { foreground: true });
  assert.ok(change > 4 * SAME, `the frame changed by only ${change.toFixed(2)} levels on the structure`);
  // The chain's line sums the times shown beside its stages.
  const line = await page.textContent('#chain-ms');
  const stage = await page.textContent('#chain-list .ms');
  assert.equal(Number(/([\d.]+) ms/.exec(line)[1]), Number(/([\d.]+) ms/.exec(stage)[1]), `${line} vs ${stage}`);
  assert.deepEqual(page.errors, []);
});

test('a link with the scene restores it in a new page, the preset box included', async () => {
  const page = shared;
  await page.evaluate(() => window.ivie.settled());
  await page.waitForTimeout(100); // the URL follows a change after 50 ms
  const url = page.url();
  assert.match(url, /#scene=/);
  const want = await page.evaluate(() => window.ivie.scene);
  const first = await pixels(page);
  const copy = await open(url);
  await copy.evaluate(() => window.ivie.settled());
  const got = await copy.evaluate(() => window.ivie.scene);
  for (const k of ['volume', 'camera', 'transfer', 'render']) assert.deepEqual(got[k], want[k], `scene.${k}`);
  assert.equal(await copy.locator('#chain-list li[data-op="gaussian"]').count(), 1, 'the chain editor shows the stage');
  assert.equal(await copy.inputValue('#preset-select'), 'fire', 'the preset box names the colours shown');
  const second = await pixels(copy);
  await copy.screenshot({ path: path.join(shots, '06-restored.png') });
  // Same scene, same size, a deterministic renderer: the same image up to JPEG noise.
  const diff = meanAbsDiff(first, second, { foreground: true });
  assert.ok(diff < SAME, `the restored frame differs by ${diff.toFixed(2)} levels`);
  assert.deepEqual(copy.errors, []);
  await copy.close();
});

test('a bad value is refused beside its field and a later drag still turns the view', async () => {
  const page = shared;
  const patches = [];
  const onRequest = (r) => patchOf(r) && patches.push(patchOf(r));
  page.on('request', onRequest);
  // A field of view of 500 is answered in the control's words and never sent.
  await page.fill('#fov-num', '500');
  await page.dispatchEvent('#fov-num', 'change');
  assert.equal(await messageAt(page, 'camera.fov_y_deg'), 'Field of view must be between 1° and 179° (not 500°).');
  const n = (await stats(page)).stillFrames;
  const eye0 = (await held(page)).camera.eye;
  await drag(page, 120, 0);
  await nextStill(page, n);
  page.off('request', onRequest);
  assert.ok(patches.length > 0 && patches.every((p) => !p.camera || p.camera.fov_y_deg !== 500), 'fov 500 was never sent');
  assert.notDeepEqual((await held(page)).camera.eye, eye0, 'the drag turned the view on the server');
  await page.screenshot({ path: path.join(shots, '07-bad-fov-then-drag.png') });
  // A value the page cannot check itself is refused by the server: the last accepted value is
  // back in force, the reason is beside the control once in plain words, and a later edit of the
  // same section still goes through.
  await page.evaluate(() => window.ivie.change({ render: { ...window.ivie.scene.render, slices: -5 } }));
  const text = await messageAt(page, 'render.slices');
  assert.match(text, /^Still quality must be/, text);
  assert.doesNotMatch(text, /render\.slices/, 'the server field is in the tooltip only');
  assert.match(await page.getAttribute('[data-field="render.slices"] > .field-error', 'title'), /render\.slices/);
  await page.evaluate(() => window.ivie.settled());
  assert.equal(await page.evaluate(() => window.ivie.scene.render.slices), 0, 'the accepted value is back');
  await page.fill('#iso-values', '80, 140');
  await page.dispatchEvent('#iso-values', 'change');
  await page.evaluate(() => window.ivie.settled());
  assert.deepEqual((await held(page)).render.iso.values, [80, 140], 'the iso edit after the refusal went through');
  await page.screenshot({ path: path.join(shots, '08-refused-by-server.png') });
  page.errors = withoutRefusals(page.errors);
  assert.deepEqual(page.errors, []);
});

test('each silent change of old now shows a message and sends nothing', async () => {
  const page = shared;
  await page.selectOption('#op-select', 'median');
  await page.click('#op-add');
  await page.locator('#chain-list li[data-op="median"]').waitFor();
  await page.evaluate(() => window.ivie.settled());
  const before = await page.evaluate(() => JSON.stringify(window.ivie.scene));
  const chainBefore = JSON.stringify(JSON.parse(before).transfer.chain);
  // Letters in a number field: the browser reads them as nothing (badInput), never as 0.
  await page.fill('#fov-num', '');
  await page.focus('#fov-num');
  await page.keyboard.type('1e');
  await page.dispatchEvent('#fov-num', 'change');
  assert.match(await messageAt(page, 'camera.fov_y_deg'), /^Field of view needs a number between 1° and 179°/);
  // Opacity outside 0..1 and a value beyond the neighbouring points are refused, not clamped.
  await page.evaluate(() => window.ivie.tf.select(1));
  await page.fill('#pt-alpha', '5');
  await page.dispatchEvent('#pt-alpha', 'change');
  assert.equal(await messageAt(page, 'point.alpha'), 'Opacity must be between 0 and 1 (not 5).');
  await page.fill('#pt-value', '-99999');
  await page.dispatchEvent('#pt-value', 'change');
  assert.match(await messageAt(page, 'point.value'), /^Value must be between .* \(not -99999\)\. A point stays between its neighbours\.$/);
  // An even median size is refused (it used to become 5 silently).
  const size = page.locator('#chain-list li[data-op="median"] input[type=number]').first();
  await size.fill('4');
  await size.dispatchEvent('change');
  assert.equal(await messageAt(page, 'transfer.chain[1].size'), 'Median size must be 3, 5 or 7 (not 4).');
  // Letters in the Gaussian's sigma: a message, and its slider stays (it jumped to mid-range).
  const sigma = page.locator('[data-field="transfer.chain[0].sigma[0]"]');
  const slid = await sigma.locator('input[type=range]').inputValue();
  await sigma.locator('input[type=number]').fill('');
  await sigma.locator('input[type=number]').focus();
  await page.keyboard.type('1e');
  await sigma.locator('input[type=number]').dispatchEvent('change');
  assert.match(await messageAt(page, 'transfer.chain[0].sigma[0]'), /^Gaussian sigma needs a number/);
  assert.equal(await sigma.locator('input[type=range]').inputValue(), slid, 'the slider stayed');
  // Iso values that are not numbers.
  await page.fill('#iso-values', '80, 1e999');
  await page.dispatchEvent('#iso-values', 'change');
  assert.match(await messageAt(page, 'render.iso'), /“1e999” is not a number/);
  await page.locator('#tf-point').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(shots, '09-silent-changes-refused.png') });
  await page.evaluate(() => window.ivie.settled());
  assert.equal(await page.evaluate(() => JSON.stringify(window.ivie.scene.transfer.chain)), chainBefore, 'size 4 was not sent');
  const after = JSON.parse(await page.evaluate(() => JSON.stringify(window.ivie.scene)));
  const was = JSON.parse(before);
  assert.deepEqual(after.transfer.colormap, was.transfer.colormap, 'the colour map is as it was');
  assert.deepEqual(after.camera, was.camera, 'the camera is as it was');
  // Remove the median again; correcting a field clears its message.
  await page.click('#chain-list li[data-op="median"] button[title="Remove"]');
  await page.fill('#fov-num', '30');
  await page.dispatchEvent('#fov-num', 'change');
  await page.locator('[data-field="camera.fov_y_deg"] > .field-error').waitFor({ state: 'detached' });
  await page.evaluate(() => window.ivie.settled());
  assert.deepEqual(page.errors, []);
});

test('a window / level stage at its defaults keeps the picture, and Auto keeps it visible', async () => {
  const page = shared;
  await page.evaluate(() => window.ivie.settled());
  const base = await pixels(page);
  let n = (await stats(page)).stillFrames;
  await page.selectOption('#op-select', 'window');
  await page.click('#op-add');
  await page.waitForFunction(() => window.ivie.scene.transfer.chain.at(-1)?.op === 'window');
  await nextStill(page, n);
  await page.evaluate(() => window.ivie.settled());
  const windowed = await pixels(page);
  await page.screenshot({ path: path.join(shots, '10-window-level.png') });
  // Not black: as much structure as before (2% of the view, as for the first frame) ...
  assert.ok(windowed.differ > 0.02, `only ${(windowed.differ * 100).toFixed(2)}% of the pixels are not background`);
  // ... and the same picture: the stage maps the data linearly onto [0, 1] and the colour map
  // was rescaled with it; what is left is float rounding and JPEG noise.
  const diff = meanAbsDiff(base, windowed, { foreground: true });
  assert.ok(diff < 2 * SAME, `the picture changed by ${diff.toFixed(2)} levels`);
  const map = await page.evaluate(() => window.ivie.scene.transfer.colormap);
  // The old map's points, moved by the same linear map as the data: about [0, 1] (its first point
  // may lie a little below the data's minimum).
  assert.ok(map.every((p) => p[0] >= -0.05 && p[0] <= 1.05), `map rescaled to the window's [0, 1]: ${JSON.stringify(map)}`);
  n = (await stats(page)).stillFrames;
  await page.click('#auto-contrast');
  await nextStill(page, n);
  const auto = await pixels(page);
  await page.screenshot({ path: path.join(shots, '11-window-auto.png') });
  assert.ok(auto.differ > 0.02, `after Auto only ${(auto.differ * 100).toFixed(2)}% of the pixels are not background`);
  assert.deepEqual(page.errors, []);
});

test('undo restores the previous frame (same ETag), redo the next; reset view returns home', async () => {
  const page = shared;
  await page.evaluate(() => window.ivie.settled());
  // Let the last edit be recorded (edits rest 250 ms before they become an undo step).
  const recorded = () => page.waitForFunction(() => {
    const h = window.ivie.history;
    const { image, ...now } = window.ivie.scene;
    const { image: _, ...top } = h.states[h.at];
    return JSON.stringify(top) === JSON.stringify(now);
  });
  await recorded();
  const e0 = await page.evaluate(() => window.ivie.lastFrame.etag);
  let n = (await stats(page)).stillFrames;
  await page.selectOption('#preset-select', 'ice');
  await nextStill(page, n);
  await recorded();
  const e1 = await page.evaluate(() => window.ivie.lastFrame.etag);
  assert.notEqual(e1, e0, 'the edit changed the frame');
  await page.focus('#viewer');
  n = (await stats(page)).stillFrames;
  await page.keyboard.press('Control+z');
  await nextStill(page, n);
  assert.equal(await page.evaluate(() => window.ivie.lastFrame.etag), e0, 'Ctrl-Z: the frame before the edit');
  assert.notEqual(await page.inputValue('#preset-select'), 'ice');
  await page.screenshot({ path: path.join(shots, '12-undo.png') });
  n = (await stats(page)).stillFrames;
  await page.keyboard.press('Control+Shift+Z');
  await nextStill(page, n);
  assert.equal(await page.evaluate(() => window.ivie.lastFrame.etag), e1, 'Ctrl-Shift-Z: the frame after it');
  // Reset view: the same home camera whatever the view was turned to.
  n = (await stats(page)).stillFrames;
  await page.click('#reset-view');
  await nextStill(page, n);
  const home = await page.evaluate(() => window.ivie.scene.camera);
  n = (await stats(page)).stillFrames;
  await drag(page, -150, 60);
  await nextStill(page, n);
  assert.notDeepEqual(await page.evaluate(() => window.ivie.scene.camera), home);
  n = (await stats(page)).stillFrames;
  await page.click('#reset-view');
  await nextStill(page, n);
  assert.deepEqual(await page.evaluate(() => window.ivie.scene.camera), home, 'reset view goes home');
  assert.deepEqual(page.errors, []);
});

// A little-endian ImageJ TIFF stack (8-bit, uncompressed, one strip per page) of a bright ball,
// written here by hand so that the upload is checked with a file made apart from the server;
// with `frames` > 1 a time-lapse hyperstack whose ball grows by 4 voxels a time point.
function imagejTiff(nx, ny, nz, frames = 1, channels = 1) {
  const time = frames > 1 ? `frames=${frames}\nhyperstack=true\n` : '';
  const chan = channels > 1 ? `channels=${channels}\nhyperstack=true\nmode=composite\n` : '';
  const desc = Buffer.from(`ImageJ=1.54f\nimages=${nz * frames * channels}\n${chan}slices=${nz}\n${time}unit=micron\nspacing=2.0\n\0`, 'latin1');
  const pages = nz * frames * channels;
  const tags = 10;
  const ifd = 2 + tags * 12 + 4;
  const page = ifd + nx * ny;
  const first = 8 + desc.length;
  const buf = Buffer.alloc(first + pages * page);
  buf.write('II', 0, 'latin1');
  buf.writeUInt16LE(42, 2);
  buf.writeUInt32LE(first, 4);
  desc.copy(buf, 8);
  for (let p = 0; p < pages; p++) {
    // ImageJ's page order: channel fastest, then slice, then time point.
    const c = p % channels;
    const k = Math.floor(p / channels) % nz;
    const radius = (c ? 7 : 12) + 4 * Math.floor(p / (nz * channels));
    const cx = nx / 2 + (c ? nx / 4 : 0);
    const at = first + p * page;
    const data = at + ifd;
    const entries = [[256, 4, nx], [257, 4, ny], [258, 3, 8], [259, 3, 1], [262, 3, 1], [270, 2, desc.length, 8],
      [273, 4, data], [277, 3, 1], [278, 4, ny], [279, 4, nx * ny]];
    buf.writeUInt16LE(tags, at);
    entries.forEach(([tag, type, count, value = count], i) => {
      const e = at + 2 + i * 12;
      buf.writeUInt16LE(tag, e);
      buf.writeUInt16LE(type, e + 2);
      buf.writeUInt32LE(type === 2 ? count : 1, e + 4);
      if (type === 3) buf.writeUInt16LE(value, e + 8);
      else buf.writeUInt32LE(value, e + 8);
    });
    buf.writeUInt32LE(p + 1 < pages ? first + (p + 1) * page : 0, at + 2 + tags * 12);
    for (let j = 0; j < ny; j++) {
      for (let i = 0; i < nx; i++) {
        // A ball of `radius` voxels (z spacing 2) over a dim background of 10; channel 1's ball
        // is smaller and off to the side, so both show in a composite.
        const r2 = (i - cx) ** 2 + (j - ny / 2) ** 2 + (2 * (k - nz / 2)) ** 2;
        buf[data + j * nx + i] = r2 < radius * radius ? 200 - Math.round((150 * r2) / (radius * radius)) : 10;
      }
    }
  }
  return buf;
}

test('a TIFF from this computer uploads, is listed and renders; an unreadable file says why', async () => {
  const page = shared;
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-upload-'));
  const file = path.join(dir, 'cell.tif');
  fs.writeFileSync(file, imagejTiff(48, 40, 12));
  const n = (await stats(page)).stillFrames;
  await page.setInputFiles('#upload-input', file);
  await page.waitForFunction(() => window.ivie.scene.volume.path === 'uploads/cell.tif', null, { timeout: 30000 });
  await nextStill(page, n);
  await page.evaluate(() => window.ivie.settled());
  const p = await pixels(page);
  await page.screenshot({ path: path.join(shots, '13-uploaded.png') });
  assert.ok(p.differ > 0.02, `the uploaded ball covers only ${(p.differ * 100).toFixed(2)}% of the view`);
  assert.match(await page.textContent('#upload-status'), /opened uploads\/cell\.tif \(48 × 40 × 12\)/);
  const listed = await page.evaluate(async () => (await (await fetch('/api/v1/volumes')).json()).volumes.map((v) => v.name));
  assert.ok(listed.includes('uploads/cell.tif'), `listed: ${listed}`);
  assert.deepEqual(fs.readdirSync(path.join(dataRoot, 'uploads')), ['cell.tif']);
  // A text file dropped onto the view: a plain message beside the upload button, nothing kept.
  await page.evaluate(() => {
    const dt = new DataTransfer();
    dt.items.add(new File(['just some notes, not a volume'], 'notes.tif', { type: 'image/tiff' }));
    const v = document.getElementById('viewer');
    v.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
    v.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  });
  const text = await messageAt(page, 'file');
  assert.match(text, /^“notes\.tif” cannot be opened as a volume: this is not a TIFF image, although its name says so .*save it from Fiji as TIFF/, text);
  assert.doesNotMatch(text, /magic|II\*/, 'no file-format jargon');
  await page.locator('div[data-field="file"]').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(shots, '14-upload-refused.png') });
  assert.deepEqual(fs.readdirSync(path.join(dataRoot, 'uploads')), ['cell.tif'], 'the unreadable file was deleted');
  assert.equal(await page.evaluate(() => window.ivie.scene.volume.path), 'uploads/cell.tif', 'the view kept its volume');
  page.errors = withoutRefusals(page.errors);
  assert.deepEqual(page.errors, []);
  fs.rmSync(dir, { recursive: true, force: true });
});

test('a newcomer\'s own two-channel TIFF opens as a green / magenta composite without touching a control', async () => {
  const page = shared;
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-upload-'));
  const file = path.join(dir, 'two-stains.tif');
  fs.writeFileSync(file, imagejTiff(64, 48, 12, 1, 2));
  const n = (await stats(page)).stillFrames;
  await page.setInputFiles('#upload-input', file);
  await page.waitForFunction(() => window.ivie.scene.volume.path === 'uploads/two-stains.tif', null, { timeout: 30000 });
  await nextStill(page, n);
  await page.evaluate(() => window.ivie.settled());
  const p = await pixels(page);
  await page.screenshot({ path: path.join(shots, '13b-uploaded-two-channels.png') });
  const h = hues(p);
  // Channel 0's ball covers ~20% of the view and channel 1's ~5% (in front of it in part): each
  // shows in its own colour well above the 0.5% a stray edge could give.
  assert.ok(h.green > 0.005 && h.magenta > 0.005, `green ${h.green}, magenta ${h.magenta}`);
  const s = await held(page);
  assert.equal(s.channels.length, 2, 'the server opened both channels');
  assert.ok(await page.isVisible('#channel-list li[data-channel="1"]'), 'a row per channel');
  page.errors = withoutRefusals(page.errors);
  assert.deepEqual(page.errors, []);
  fs.rmSync(dir, { recursive: true, force: true });
});

test('a time-lapse stack offers a time-point slider; another time point shows its own samples in the same colours', async () => {
  const page = shared;
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'ivie-upload-'));
  const file = path.join(dir, 'growth.tif');
  fs.writeFileSync(file, imagejTiff(48, 40, 12, 3));
  let n = (await stats(page)).stillFrames;
  await page.setInputFiles('#upload-input', file);
  await page.waitForFunction(() => window.ivie.scene.volume.path === 'uploads/growth.tif', null, { timeout: 30000 });
  await nextStill(page, n);
  assert.ok(await page.isVisible('#time'), 'the slider is shown for a stack of 3 time points');
  assert.equal(await page.getAttribute('#time', 'max'), '2');
  assert.equal(await page.textContent('#time-out'), '1 of 3');
  // The loader's note in the page's words: the slider, not a scene field, picks the time point.
  const notes = await page.textContent('#volume-info');
  assert.match(notes, /3 time points: the Time point slider picks one/, notes);
  assert.doesNotMatch(notes, /volume\.time/);
  const first = await pixels(page);
  const before = await held(page);
  n = (await stats(page)).stillFrames;
  await page.locator('#time').fill('2');
  await nextStill(page, n);
  const later = await pixels(page);
  const after = await held(page);
  await page.screenshot({ path: path.join(shots, '15-time-point.png') });
  assert.equal(after.volume.time, 2, 'the server holds time point 2');
  assert.equal(await page.textContent('#time-out'), '3 of 3');
  assert.deepEqual(after.transfer.colormap, before.transfer.colormap, 'the colours stay');
  assert.ok(later.differ > first.differ * 1.5, `the ball grew: ${first.differ.toFixed(3)} -> ${later.differ.toFixed(3)} of the view`);
  // The earlier upload has one time point: no slider (and the tests after this one go on with it).
  await page.selectOption('#volume-select', 'uploads/cell.tif');
  await page.evaluate(() => window.ivie.settled());
  assert.ok(!(await page.isVisible('#time')), 'no slider for one time point');
  assert.equal((await held(page)).volume.time, 0);
  page.errors = withoutRefusals(page.errors);
  assert.deepEqual(page.errors, []);
  fs.rmSync(dir, { recursive: true, force: true });
});

test('another volume starts from its own defaults: no chain, iso value or message of the one before', async () => {
  const page = shared;
  // The time-lapse test left uploads/cell.tif, opened from the list: the message about the upload
  // of growth.tif went with the volume it was about.
  assert.equal(await page.evaluate(() => window.ivie.scene.volume.path), 'uploads/cell.tif');
  assert.equal(await page.textContent('#upload-status'), '');
  // A chain and iso-surfaces on this volume.
  await page.selectOption('#op-select', 'gaussian');
  await page.click('#op-add');
  await page.locator('#chain-list li[data-op="gaussian"]').waitFor();
  await page.evaluate(() => window.ivie.settled());
  await page.fill('#iso-values', '120');
  await page.dispatchEvent('#iso-values', 'change');
  await afterStill(page, () => page.selectOption('#mode-select', 'isosurface'));
  const chained = await held(page);
  assert.equal(chained.transfer.chain.length, 1, 'the Gaussian is on the server');
  assert.deepEqual(chained.render.iso.map((i) => i.value), [120]);
  // A composite, then a single-channel volume: the chain is never sent with either, and neither
  // the iso value nor its mode comes along.
  const bodies = await patchesDuring(page, async () => {
    await page.selectOption('#volume-select', 'uploads/two-stains.tif');
    await page.evaluate(() => window.ivie.settled());
    const two = await held(page);
    assert.equal(two.channels.length, 2, 'the composite of the file');
    assert.deepEqual(two.transfer.chain, [], 'no hidden chain under the composite');
    await page.selectOption('#volume-select', 'uploads/growth.tif');
    await page.evaluate(() => window.ivie.settled());
  });
  assert.ok(bodies.every((b) => !(b.transfer?.chain?.length)), `a chain was sent: ${JSON.stringify(bodies)}`);
  const next = await held(page);
  assert.deepEqual(next.transfer.chain, [], 'no stage on the new volume');
  assert.equal(next.render.mode, 'composite', 'the iso-surface mode stayed with its values');
  assert.deepEqual(next.render.iso.values, [], 'no iso value carried');
  // The server ran no stage for the new volume's histogram, and the page shows none.
  const h = await page.evaluate(async () => (await fetch(`/api/v1/sessions/${window.ivie.sessionId}/histogram`)).json());
  assert.deepEqual(h.stage_ms, []);
  assert.equal(await page.locator('#chain-list li').count(), 0, 'the chain editor is empty');
  assert.equal(await page.inputValue('#iso-values'), '');
  assert.equal(await page.inputValue('#mode-select'), 'composite');
  assert.ok((await pixels(page)).differ > 0.02, 'auto-contrast shows the new volume');
  // Channel 0 of the composite shown alone gets no chain either.
  await page.selectOption('#volume-select', 'uploads/two-stains.tif');
  await page.evaluate(() => window.ivie.settled());
  await afterStill(page, () => page.selectOption('#channel-select', '0'));
  assert.deepEqual((await held(page)).transfer.chain, [], 'one channel of the composite: no chain');
  // The tests after this one go on with the one-time-point upload.
  await page.selectOption('#volume-select', 'uploads/cell.tif');
  await page.evaluate(() => window.ivie.settled());
  page.errors = withoutRefusals(page.errors);
  assert.deepEqual(page.errors, []);
});

test('the voxel size typed in the Volume panel is the scene\'s volume.spacing: the box follows, the file\'s comes back', async () => {
  const page = shared;
  assert.equal(await page.evaluate(() => window.ivie.scene.volume.path), 'uploads/cell.tif');
  // ImageJ stored z = 2 µm and no x/y size (1 assumed).
  assert.deepEqual(await Promise.all(['x', 'y', 'z'].map((a) => page.inputValue(`#spacing-${a}`))), ['1', '1', '2']);
  assert.match(await page.textContent('#volume-info'), /no x\/y voxel size: 1 is assumed; type the real one under Voxel size/);
  const before = await pixels(page);
  // 0 is refused beside the fields, and nothing is sent.
  const refused = await patchesDuring(page, async () => {
    await page.fill('#spacing-z', '0');
    await page.dispatchEvent('#spacing-z', 'change');
  });
  assert.equal(await messageAt(page, 'volume.spacing'), 'Voxel size along z must be more than 0 (not 0).');
  assert.deepEqual(refused, []);
  // The real z-step, 6 µm: three times as tall a box, and another picture.
  const tall = await afterStill(page, async () => {
    await page.fill('#spacing-z', '6');
    await page.dispatchEvent('#spacing-z', 'change');
  });
  await page.locator('[data-field="volume.spacing"] > .field-error').waitFor({ state: 'detached' });
  assert.deepEqual((await held(page)).volume.spacing, [1, 1, 6]);
  assert.equal((await page.evaluate(() => window.ivie.box)).hi[2], 11 * 6, 'the box is 11 steps of 6 µm tall');
  assert.ok(meanAbsDiff(before, tall) > 2 * SAME, 'the taller box draws another picture');
  await page.locator('div[data-field="volume.spacing"]').screenshot({ path: path.join(shots, '15a-voxel-size.png') });
  assert.ok(await page.isVisible('#spacing-file'), 'a way back to the file\'s size');
  // Back to the file's: the same picture as before.
  const back = await afterStill(page, () => page.click('#spacing-file'));
  assert.equal((await held(page)).volume.spacing, undefined);
  assert.equal(await page.inputValue('#spacing-z'), '2');
  assert.ok(meanAbsDiff(before, back) < SAME, 'the file\'s voxel size draws the first picture again');
  page.errors = withoutRefusals(page.errors);
  assert.deepEqual(page.errors, []);
});

test('a reloaded link holds the whole view: overlays, mode, lighting, clip box, channel colours and time', async () => {
  const page = await open();
  const views = [];
  for (const [vol, setUp] of [
    ['uploads/two-stains.tif', async () => {
      await page.selectOption('#mode-select', 'mip');
      await page.check('#shading');
      for (const id of ['#ov-scale-bar', '#ov-axes', '#ov-box']) await page.check(id);
      await page.locator('summary', { hasText: 'Clipping' }).click();
      await page.check('#clip-on');
      const box = await page.evaluate(() => window.ivie.box);
      await page.locator('#clip-x-max').fill(String(box.hi[0] * 0.6));
      await page.dispatchEvent('#clip-x-max', 'change');
      await page.locator('#channel-list li[data-channel="1"] input[type=color]').fill('#00ffff');
    }],
    ['uploads/growth.tif', () => page.locator('#time').fill('2')],
  ]) {
    await page.selectOption('#volume-select', vol);
    await page.evaluate(() => window.ivie.settled());
    await afterStill(page, setUp);
    await page.waitForTimeout(100); // the URL follows a change after 50 ms
    views.push([page.url(), await held(page), await pixels(page)]);
  }
  await page.close();
  for (const [url, want, first] of views) {
    const copy = await open(url);
    const got = await held(copy);
    for (const k of ['volume', 'render', 'clip', 'channels', 'transfer']) assert.deepEqual(got[k], want[k], `${want.volume.path}: scene.${k}`);
    for (const k of ['scale_bar', 'axes', 'box']) assert.equal(got.image[k], want.image[k], `${want.volume.path}: image.${k}`);
    const second = await pixels(copy);
    const diff = meanAbsDiff(first, second, { foreground: true });
    assert.ok(diff < SAME, `${want.volume.path}: the reloaded frame differs by ${diff.toFixed(2)} levels`);
    if (want.volume.time) {
      assert.equal(await copy.inputValue('#time'), String(want.volume.time), 'the time slider');
    } else {
      await copy.screenshot({ path: path.join(shots, '15b-link-restored.png') });
      for (const id of ['#ov-scale-bar', '#ov-axes', '#ov-box', '#shading', '#clip-on']) assert.ok(await copy.isChecked(id), `${id} ticked`);
      assert.equal(await copy.inputValue('#mode-select'), 'mip');
      assert.equal(await copy.inputValue('#channel-list li[data-channel="1"] input[type=color]'), '#00ffff');
    }
    assert.deepEqual(copy.errors, []);
    await copy.close();
  }
});

// Reads a download link's blob in the page as bytes.
async function downloadBytes(page, selector) {
  return page.evaluate(async (sel) => {
    const a = document.querySelector(sel);
    return Array.from(new Uint8Array(await (await fetch(a.href)).arrayBuffer()));
  }, selector);
}

test('a snapshot has the view\'s shape by default, or the size chosen', async () => {
  const page = shared;
  await page.locator('summary', { hasText: 'Snapshot and movie' }).click();
  const [vw, vh] = await page.evaluate(() => window.ivie.viewer.size());
  const w = Number(await page.inputValue('#snap-w'));
  const h = Number(await page.inputValue('#snap-h'));
  assert.ok(Math.abs(w / h - vw / vh) < 0.01, `snapshot ${w}×${h} for a ${vw}×${vh} view`);
  await page.uncheck('#snap-view');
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
  // 0 frames is answered beside the field (it used to surface a raw drawImage exception).
  await page.fill('#movie-frames', '0');
  await page.click('#movie-make');
  assert.equal(await messageAt(page, 'movie'), 'Frames must be between 2 and 720 (not 0).');
  await page.fill('#movie-frames', '4');
  // A movie over time needs a time-lapse stack: this one has one time point, and says so.
  await page.selectOption('#movie-kind', 'time');
  await page.click('#movie-make');
  assert.match(await page.textContent('#movie-status'), /one time point/);
  await page.selectOption('#movie-kind', 'orbit');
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
      const size = await page.evaluate(async (n) => {
        const v = document.createElement('video');
        v.muted = true;
        v.src = document.querySelector('#downloads a').href;
        await new Promise((resolve, reject) => {
          v.onloadeddata = resolve;
          v.onerror = () => reject(new Error(`video error ${v.error && v.error.code} (${v.error && v.error.message}), ${n} bytes`));
        });
        return [v.videoWidth, v.videoHeight];
      }, bytes.length);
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

// A two-level OME-Zarr v2 store of uint8 (NGFF 0.4, no compressor): a bright ball in 16³, and its
// 2x2x2 means in 8³.
function writePyramid(dir) {
  const level = (n) => {
    const v = new Uint8Array(n * n * n);
    for (let z = 0; z < n; z++) for (let y = 0; y < n; y++) for (let x = 0; x < n; x++) {
      const d = [x, y, z].map((c) => (c + 0.5) / n - 0.5);
      v[(z * n + y) * n + x] = Math.hypot(...d) < 0.35 ? 200 : 10;
    }
    return v;
  };
  const put = (name, data) => {
    fs.mkdirSync(path.dirname(path.join(dir, name)), { recursive: true });
    fs.writeFileSync(path.join(dir, name), data);
  };
  put('.zgroup', JSON.stringify({ zarr_format: 2 }));
  const axes = ['z', 'y', 'x'].map((name) => ({ name, type: 'space' }));
  put('.zattrs', JSON.stringify({ multiscales: [{ version: '0.4', axes, datasets: [
    { path: '0', coordinateTransformations: [{ type: 'scale', scale: [1, 1, 1] }] },
    { path: '1', coordinateTransformations: [{ type: 'scale', scale: [2, 2, 2] }] }] }] }));
  for (const [name, n] of [['0', 16], ['1', 8]]) {
    put(`${name}/.zarray`, JSON.stringify({ zarr_format: 2, shape: [n, n, n], chunks: [n, n, n], dtype: '|u1',
      compressor: null, fill_value: 0, order: 'C', filters: null }));
    put(`${name}/0.0.0`, level(n));
  }
}

test('a pyramid\'s frames say the level drawn in the overlay; a plain file shows none', async () => {
  writePyramid(path.join(dataRoot, 'ball.ome.zarr'));
  const page = await open();
  assert.ok(await page.isHidden('#ov-level-box'), 'the demo has no levels');
  const n = (await stats(page)).stillFrames;
  await page.selectOption('#volume-select', 'ball.ome.zarr');
  await nextStill(page, n);
  // The server's budget holds level 0 whole: every frame draws it.
  assert.ok(await page.isVisible('#ov-level-box'), 'a pyramid shows its level');
  assert.equal(await page.textContent('#ov-level'), '0');
  await page.screenshot({ path: path.join(shots, '18-pyramid-level.png') });
  const m = (await stats(page)).stillFrames;
  await page.selectOption('#volume-select', 'demo');
  await nextStill(page, m);
  assert.ok(await page.isHidden('#ov-level-box'), 'back on the demo: no level');
  assert.deepEqual(page.errors, []);
  await page.close();
});
