// The web client's entry point: holds the scene, opens the session, and wires the viewer and the
// panels to it. Depends on: every other module in js/.
import * as api from './api.js';
import { showBoundary } from './boundary.js';
import * as cam from './camera.js';
import { ChainEditor, OPERATORS } from './chain.js';
import { percentile, PRESETS, ramp, recolor } from './colormaps.js';
import { clearErrors, clearGlobalError, showError } from './errors.js';
import { FrameScheduler } from './frames.js';
import { readHistogram } from './histogram.js';
import { makeMovie, orbitPath, viewsPath } from './movie.js';
import { clone, defaultScene, fromHex, sceneFromHash, sceneToHash, toHex, withDefaults } from './scene.js';
import { TransferEditor } from './transfer.js';
import { Viewer } from './viewer.js';

const $ = (id) => document.getElementById(id);

// Everything the page knows; exposed as window.ivie for the browser tests and for debugging.
const app = {
  scene: defaultScene(),
  volumes: [],
  box: { lo: [0, 0, 0], hi: [1, 1, 1] },
  sessionId: '',
  scheduler: null,
  histogram: null,
  views: [],
  movieAbort: null,
  lastFrame: null,
};
window.ivie = app;

// The listing entry of a volume path (the demo volume included when the server lists it).
const volumeEntry = (path) => app.volumes.find((v) => (v.path ?? v.name) === path);

function updateBox() {
  const v = volumeEntry(app.scene.volume.path);
  if (v && v.dims) app.box = cam.volumeBox(v.dims, v.spacing || [1, 1, 1]);
}

// The default view of the current volume as an explicit camera (the arcball needs one).
function homeCamera() {
  return cam.orbitCamera(app.box, { projection: app.scene.camera.projection || 'perspective' });
}

let urlTimer = 0;
// Applies scene sections locally and sends them; the URL follows shortly after.
function change(sections, { motion = false } = {}) {
  Object.assign(app.scene, clone(sections));
  app.scheduler.change(clone(sections), { motion });
  clearTimeout(urlTimer);
  urlTimer = setTimeout(() => history.replaceState(null, '', sceneToHash(app.scene)), motion ? 400 : 50);
}

const setCamera = (c, opts) => change({ camera: cam.rounded(c) }, opts);
const setRender = (part) => change({ render: { ...app.scene.render, ...part } });
const setTransfer = (part, opts) => change({ transfer: { ...app.scene.transfer, ...part } }, opts);

// ---- histograms ----------------------------------------------------------------------------

async function refreshHistogram() {
  try {
    const h = await api.histogram(app.sessionId);
    app.histogram = readHistogram(h);
    tf.setHistogram(app.histogram);
    $('hist-range').textContent = `${+app.histogram.lo.toPrecision(5)} … ${+app.histogram.hi.toPrecision(5)}`;
    const times = h.stage_ms ?? h.chain_ms ?? (h.stages && h.stages.map((s) => s.ms ?? s.compute_ms));
    if (times) chain.setTimes(times);
    return app.histogram;
  } catch (err) {
    showError(err);
    return null;
  }
}

async function refreshBoundary() {
  $('bh-status').textContent = 'detecting…';
  try {
    const answer = await api.boundaryHistogram(app.sessionId);
    const isos = showBoundary($('bh-canvas'), $('iso-buttons'), answer, (v) => {
      setRender({ mode: 'iso', iso: { ...(app.scene.render.iso || {}), values: [v] } });
      syncControls();
    });
    $('bh-status').textContent = isos.length ? `${isos.length} iso-value${isos.length > 1 ? 's' : ''} found` : 'no boundary found';
  } catch (err) {
    $('bh-status').textContent = '';
    showError(err);
  }
}

// The data range for parameter sliders: the histogram's, else the type's.
function dataRange() {
  if (app.histogram) return [app.histogram.lo, app.histogram.hi];
  const v = volumeEntry(app.scene.volume.path);
  return v && v.type === 'uint16' ? [0, 65535] : [0, 255];
}

// Sets a ramp over the histogram's 1st..99.5th percentiles; false when there is no histogram.
function autoContrast() {
  if (!app.histogram) return false;
  const lo = percentile(app.histogram, 0.01);
  const hi = percentile(app.histogram, 0.995);
  const alpha = Math.max(...app.scene.transfer.colormap.map((p) => p[4])) || 0.2;
  const map = ramp($('preset-select').value, lo, hi > lo ? hi : lo + 1, alpha);
  tf.setColormap(map);
  setTransfer({ colormap: map });
  return true;
}

// ---- panels --------------------------------------------------------------------------------

const tf = new TransferEditor($('tf-canvas'), {
  onChange: (colormap, opts) => setTransfer({ colormap }, opts),
  onSelect: (p) => {
    $('tf-point').disabled = !p;
    if (!p) return;
    $('pt-value').value = +p[0].toPrecision(6);
    $('pt-alpha').value = +p[4].toFixed(3);
    $('pt-color').value = toHex(p.slice(1, 4));
  },
});

const chain = new ChainEditor($('chain-list'), {
  onChange: (c) => setTransfer({ chain: c }),
  range: dataRange,
});

// A slider and its number field as one control; commit(value) when settled.
function bindPair(rangeId, numId, commit) {
  const r = $(rangeId);
  const n = $(numId);
  r.addEventListener('input', () => (n.value = r.value));
  r.addEventListener('change', () => commit(Number(r.value)));
  n.addEventListener('change', () => {
    r.value = n.value;
    commit(Number(n.value));
  });
}

function fillVolumes() {
  const sel = $('volume-select');
  const paths = app.volumes.map((v) => v.path ?? v.name);
  if (!paths.includes(app.scene.volume.path)) paths.unshift(app.scene.volume.path);
  sel.replaceChildren(...paths.map((p) => new Option(p, p)));
}

// Puts every control in step with app.scene (after loading, a link or a volume change).
function syncControls() {
  const s = app.scene;
  $('volume-select').value = s.volume.path;
  const v = volumeEntry(s.volume.path);
  const info = $('volume-info');
  info.replaceChildren();
  if (v) {
    const unit = v.unit ? ` ${v.unit}` : '';
    const rows = [['dims', (v.dims || []).join(' × ')], ['spacing', (v.spacing || []).map((x) => +x.toPrecision(4)).join(' × ') + unit],
      ['type', v.type ?? '?'], ['channels', String(v.channels ?? 1)]];
    for (const [k, val] of rows) info.append(Object.assign(document.createElement('dt'), { textContent: k }),
      Object.assign(document.createElement('dd'), { textContent: val }));
  }
  const channels = (v && v.channels) || 1;
  $('channel-select').replaceChildren(...Array.from({ length: channels }, (_, i) => new Option(`channel ${i}`, String(i))));
  $('channel-select').value = String(s.volume.channel ?? 0);
  $('volume-title').textContent = s.volume.path;
  $('method-select').value = s.render.method;
  $('mode-select').value = s.render.mode;
  $('iso-values').value = (s.render.iso?.values || []).join(', ');
  $('projection-select').value = s.camera.projection || 'perspective';
  const persp = (s.camera.projection || 'perspective') === 'perspective';
  $('fov').value = $('fov-num').value = Math.round(s.camera.fov_y_deg ?? 30);
  $('fov').disabled = $('fov-num').disabled = !persp;
  $('budget').value = $('budget-num').value = s.session?.motion_budget_ms ?? 33;
  $('quality').value = $('quality-num').value = s.image.quality ?? 90;
  $('slices').value = s.render.slices ?? 0;
  $('background').value = toHex(s.render.background || [0, 0, 0]);
  tf.setColormap(s.transfer.colormap);
  chain.setChain(s.transfer.chain || []);
}

function wirePanels() {
  $('volume-select').addEventListener('change', () => {
    app.scene.volume = { path: $('volume-select').value, channel: 0 };
    updateBox();
    app.pendingAutoContrast = true;
    change({ volume: app.scene.volume, camera: cam.rounded(homeCamera()) });
    syncControls();
  });
  $('channel-select').addEventListener('change', () => {
    app.pendingAutoContrast = true;
    change({ volume: { ...app.scene.volume, channel: Number($('channel-select').value) } });
  });
  $('method-select').addEventListener('change', () => setRender({ method: $('method-select').value }));
  $('mode-select').addEventListener('change', () => setRender({ mode: $('mode-select').value }));
  $('iso-values').addEventListener('change', () => {
    const values = $('iso-values').value.split(/[\s,;]+/).filter(Boolean).map(Number);
    setRender({ iso: { ...(app.scene.render.iso || {}), values } });
  });
  $('projection-select').addEventListener('change', () => {
    setCamera(cam.withProjection(cam.explicitCamera(app.box, app.scene.camera), $('projection-select').value));
    syncControls();
  });
  bindPair('fov', 'fov-num', (deg) => setCamera({ ...cam.explicitCamera(app.box, app.scene.camera), fov_y_deg: deg }));
  // The motion budget is a per-session server setting (docs/api.md), not part of a scene.
  bindPair('budget', 'budget-num', (ms) => change({ session: { motion_budget_ms: ms } }));
  bindPair('quality', 'quality-num', (q) => change({ image: { ...app.scene.image, quality: q } }));
  $('slices').addEventListener('change', () => setRender({ slices: Number($('slices').value) }));
  $('background').addEventListener('input', () => setRender({ background: fromHex($('background').value) }));

  $('hist-scale').addEventListener('change', () => tf.setLog($('hist-scale').value === 'log'));
  $('preset-select').replaceChildren(...Object.keys(PRESETS).map((p) => new Option(p, p)));
  $('preset-select').addEventListener('change', () => {
    const map = recolor(app.scene.transfer.colormap, $('preset-select').value);
    tf.setColormap(map);
    setTransfer({ colormap: map });
  });
  $('auto-contrast').addEventListener('click', autoContrast);
  $('pt-value').addEventListener('change', () => tf.editSelected({ 0: Number($('pt-value').value) }));
  $('pt-alpha').addEventListener('change', () => tf.editSelected({ 4: Number($('pt-alpha').value) }));
  $('pt-color').addEventListener('input', () => {
    const [r, g, b] = fromHex($('pt-color').value);
    tf.editSelected({ 1: r, 2: g, 3: b });
  });
  $('pt-remove').addEventListener('click', () => tf.removeSelected());

  $('op-select').replaceChildren(...Object.entries(OPERATORS).map(([op, o]) => new Option(o.label, op)));
  $('op-add').addEventListener('click', () => chain.add($('op-select').value));
  $('bh-refresh').addEventListener('click', refreshBoundary);

  $('snapshot').addEventListener('click', snapshot);
  $('view-save').addEventListener('click', () => {
    app.views.push(cam.explicitCamera(app.box, app.scene.camera));
    $('view-count').textContent = `${app.views.length} view${app.views.length === 1 ? '' : 's'}`;
  });
  $('view-clear').addEventListener('click', () => {
    app.views = [];
    $('view-count').textContent = '0 views';
  });
  $('movie-make').addEventListener('click', movie);
  $('movie-cancel').addEventListener('click', () => app.movieAbort?.abort());
  $('copy-link').addEventListener('click', async () => {
    history.replaceState(null, '', sceneToHash(app.scene));
    try {
      await navigator.clipboard.writeText(location.href);
      $('copy-link').textContent = 'Copied';
    } catch {
      // No clipboard (plain http on another host): the address bar holds the same link.
      $('copy-link').textContent = 'Link in address bar';
    }
    setTimeout(() => ($('copy-link').textContent = 'Copy link'), 1500);
  });
}

// ---- snapshot and movie --------------------------------------------------------------------

function offerDownload(blob, name) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.textContent = `${name} (${(blob.size / 1024).toFixed(0)} KiB)`;
  a.dataset.size = String(blob.size);
  a.dataset.type = blob.type;
  $('downloads').prepend(a);
  a.click();
  return a;
}

// The scene without the session's own settings: what the stateless render endpoint takes.
function statelessScene() {
  const { session, ...scene } = clone(app.scene);
  return scene;
}

function snapshotSize() {
  return [Number($('snap-w').value), Number($('snap-h').value)];
}

async function snapshot() {
  const [width, height] = snapshotSize();
  $('snapshot').disabled = true;
  try {
    clearErrors(['image']);
    const f = await api.render({ ...statelessScene(), image: { ...app.scene.image, width, height, format: 'png' } });
    offerDownload(f.blob, `ivie-${app.scene.volume.path.replace(/\W+/g, '_')}-${width}x${height}.png`);
  } catch (err) {
    showError(err);
  } finally {
    $('snapshot').disabled = false;
  }
}

async function movie() {
  const [width, height] = snapshotSize();
  const n = Number($('movie-frames').value);
  const current = cam.explicitCamera(app.box, app.scene.camera);
  const status = $('movie-status');
  let cameras;
  try {
    cameras = $('movie-kind').value === 'orbit' ? orbitPath(current, n) : viewsPath(app.views, n);
  } catch (err) {
    status.textContent = err.message;
    return;
  }
  app.movieAbort = new AbortController();
  $('movie-make').disabled = true;
  $('movie-cancel').disabled = false;
  try {
    const out = await makeMovie({
      scene: statelessScene(), cameras: cameras.map((c) => cam.rounded(c)), width, height,
      format: $('movie-format').value, fps: Number($('movie-fps').value), signal: app.movieAbort.signal,
      onProgress: (p, text) => {
        $('movie-progress').value = p;
        status.textContent = text;
      },
    });
    offerDownload(out.blob, out.name);
    status.textContent = `${out.frames} frames, ${(out.blob.size / 1024).toFixed(0)} KiB`;
  } catch (err) {
    status.textContent = err.name === 'AbortError' ? 'cancelled' : err.message;
    if (err instanceof api.ApiError) showError(err);
  } finally {
    $('movie-make').disabled = false;
    $('movie-cancel').disabled = true;
    app.movieAbort = null;
  }
}

// ---- session and frames --------------------------------------------------------------------

async function openSession() {
  app.sessionId = await api.createSession(app.scene);
  app.scheduler = new FrameScheduler({
    sessionId: app.sessionId,
    onFrame: (f, motion) => {
      app.lastFrame = f;
      viewer.show(f, motion);
      // The chain's evaluation time, when the server reports it (0: the result was cached).
      if (f.chainMs > 0) $('chain-ms').textContent = `chain evaluated in ${f.chainMs.toFixed(0)} ms`;
      clearGlobalError();
      setConnection('ok', 'connected');
    },
    onError: async (err) => {
      if (err.status === 404 && !err.field) {
        // The session is gone (server restarted or it expired): open a new one on the same scene.
        await openSession();
        return;
      }
      if (err.status === 0) setConnection('bad', 'server unreachable');
      showError(err);
    },
    onPatched: async (patch) => {
      clearErrors(Object.keys(patch));
      if (patch.volume || (patch.transfer && patch.transfer.chain)) {
        await refreshHistogram();
        if (app.pendingAutoContrast) {
          app.pendingAutoContrast = false;
          autoContrast();
        }
      }
    },
  });
  // Without a link, the default grey ramp over 0..255 rarely suits the data: the first frame
  // waits for the histogram and uses auto-contrast instead.
  if (app.pendingAutoContrast) {
    app.pendingAutoContrast = false;
    await refreshHistogram();
    if (!autoContrast()) app.scheduler.still();
  } else {
    app.scheduler.still();
    refreshHistogram();
  }
}

function setConnection(kind, text) {
  const b = $('connection');
  b.className = `badge ${kind}`;
  b.textContent = text;
}

const viewer = new Viewer($('viewer'), {
  camera: () => cam.explicitCamera(app.box, app.scene.camera),
  box: () => app.box,
  setCamera,
  reset: () => setCamera(homeCamera(), { motion: false }),
  resize: (width, height) => {
    if (width === app.scene.image.width && height === app.scene.image.height) return;
    app.scene.image = { ...app.scene.image, width, height };
    if (app.scheduler) change({ image: app.scene.image });
  },
});

// Applies the scene part of a link (#scene=...) over the defaults.
function sceneFromLink() {
  const part = sceneFromHash(location.hash);
  if (!part) return null;
  const s = withDefaults(part);
  s.image = { ...s.image, ...app.scene.image };
  return s;
}

async function start() {
  wirePanels();
  try {
    await api.health();
    setConnection('ok', 'connected');
  } catch (err) {
    setConnection('bad', 'server not ready');
    showError(err);
  }
  try {
    app.volumes = await api.volumes();
  } catch (err) {
    showError(err);
  }
  const [width, height] = viewer.size();
  app.scene.image = { ...app.scene.image, width, height };
  app.pendingAutoContrast = true;
  try {
    const linked = sceneFromLink();
    if (linked) {
      app.scene = linked;
      app.pendingAutoContrast = false;
    }
  } catch (err) {
    showError(err);
  }
  fillVolumes();
  updateBox();
  app.scene.camera = cam.rounded(cam.explicitCamera(app.box, app.scene.camera));
  syncControls();
  try {
    await openSession();
  } catch (err) {
    setConnection('bad', 'no session');
    showError(err);
    return;
  }
  history.replaceState(null, '', sceneToHash(app.scene));
  window.addEventListener('pagehide', () => api.deleteSession(app.sessionId));
  window.addEventListener('hashchange', () => {
    let linked;
    try {
      linked = sceneFromLink();
    } catch (err) {
      showError(err);
      return;
    }
    if (!linked || sceneToHash(linked) === sceneToHash(app.scene)) return;
    app.scene = linked;
    updateBox();
    app.scene.camera = cam.rounded(cam.explicitCamera(app.box, app.scene.camera));
    syncControls();
    change(clone(app.scene));
  });
}

app.viewer = viewer;
start();
