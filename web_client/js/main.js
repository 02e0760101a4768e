// The web client's entry point: holds the scene, opens the session, and wires the viewer and the
// panels to it; what is typed is checked here before it is sent. Depends on: every other module
// in js/.
import * as api from './api.js';
import { watchAccess } from './auth.js';
import { showBoundary } from './boundary.js';
import { SliceViews } from './slices.js';
import * as cam from './camera.js';
import { ChainEditor, OPERATORS } from './chain.js';
import { ChannelsPanel, windowMap } from './channels.js';
import { percentile, PRESETS, presetOf, ramp, recolor } from './colormaps.js';
import { clearErrors, clearField, clearGlobalError, plainReason, plainWords, showError, showMessage } from './errors.js';
import { FrameScheduler } from './frames.js';
import { readHistogram } from './histogram.js';
import { History } from './history.js';
import { makeMovie, orbitPath, timeSteps, viewsPath } from './movie.js';
import { clone, defaultScene, fromHex, sceneFromHash, sceneToHash, toHex, withDefaults } from './scene.js';
import { TransferEditor } from './transfer.js';
import { uploadVolume } from './upload.js';
import { checkList, checkNumber, show } from './validate.js';
import { Viewer } from './viewer.js';

const $ = (id) => document.getElementById(id);

// Everything the page knows; exposed as window.ivie for the browser tests and for debugging.
const app = {
  scene: defaultScene(),
  health: null,
  volumes: [],
  box: { lo: [0, 0, 0], hi: [1, 1, 1] },
  sessionId: '',
  scheduler: null,
  histogram: null,
  history: new History(),
  views: [],
  movieAbort: null,
  lastFrame: null,
  pendingAutoContrast: false, // the next histogram sets an auto-contrast ramp (new volume)
  pendingRescale: false,      // the next histogram rescales the colour map (the chain changed)
  histogramKey: '',           // the volume and chain of the last histogram asked for
  serverChannels: false,      // the next create or volume switch takes the server's default channels
  lastChannels: null,         // the composite's channels while one channel is shown alone
};
window.ivie = app;

// The listing entry of a volume path (the demo volume included when the server lists it).
const volumeEntry = (path) => app.volumes.find((v) => (v.path ?? v.name) === path);

// The voxel size in force: the scene's (volume.spacing), else the file's.
const spacingOf = (v) => app.scene.volume.spacing || v?.spacing || [1, 1, 1];

function updateBox() {
  const v = volumeEntry(app.scene.volume.path);
  if (v && v.dims) {
    app.box = cam.volumeBox(v.dims, spacingOf(v));
    slices.setVolume(v.dims);
  }
}

const slices = new SliceViews($('slice-views'), {
  fetchSlice: async (axis, index, width) => (await api.slice(app.sessionId, axis, index, width)).blob(),
  onError: (err) => showError(err),
});

let sliceTimer = 0;
// The slice views follow what they show (volume, colour maps, chains), not the camera; asked
// once edits rest, after the still frame, so they never delay the 3-D view.
function refreshSlicesSoon() {
  clearTimeout(sliceTimer);
  const s = app.scheduler.accepted;
  const key = JSON.stringify([s.volume, s.channels, s.transfer]);
  sliceTimer = setTimeout(() => (app.work = Promise.all([app.work, slices.refresh(key)])), 100);
}

// The volume's channel count (1 when the listing does not say).
const channelCount = () => volumeEntry(app.scene.volume.path)?.channels || 1;
// True when the scene shows its volume's channels as a colour composite (scene `channels`).
const composite = () => (app.scene.channels || []).length > 0;

// The default view of the current volume as an explicit camera (the arcball needs one).
function homeCamera() {
  return cam.orbitCamera(app.box, { projection: app.scene.camera.projection || 'perspective' });
}

let urlTimer = 0;
// Applies scene sections locally and sends them; the URL follows shortly after. `frame: false`
// sends them without asking for a frame (the histogram answer asks for it, see onPatched).
function change(sections, { motion = false, frame = true } = {}) {
  Object.assign(app.scene, clone(sections));
  app.scheduler.change(clone(sections), { motion, frame });
  clearTimeout(urlTimer);
  urlTimer = setTimeout(() => history.replaceState(null, '', sceneToHash(app.scene)), motion ? 400 : 50);
}
app.change = change;

// Resolves once nothing is pending: no request in flight and no histogram follow-up (for tests).
app.work = Promise.resolve();
app.settled = async () => {
  for (;;) {
    await app.scheduler.idle();
    await app.work;
    if (app.scheduler.quiet()) return;
  }
};

const setCamera = (c, opts) => change({ camera: cam.rounded(c) }, opts);
const setRender = (part) => change({ render: { ...app.scene.render, ...part } });
const setTransfer = (part, opts) => change({ transfer: { ...app.scene.transfer, ...part } }, opts);

// Checks a number field; shows the reason beside it and returns null when it does not pass.
function readNumber(input, field, spec) {
  const r = checkNumber(input.value, spec, input.validity.badInput);
  if (r.error) {
    showMessage(field, r.error, '', { local: true });
    return null;
  }
  clearField(field);
  return r.value;
}

// ---- undo and redo -------------------------------------------------------------------------

// What undo restores: the scene without the image size (that follows the window).
function undoState() {
  const { image, ...rest } = clone(app.scene);
  return { ...rest, image: { quality: image.quality, scale_bar: !!image.scale_bar, axes: !!image.axes, box: !!image.box } };
}

let recordTimer = 0;
// Records the scene once edits have rested for 250 ms (a drag or a slider is one step).
function recordSoon() {
  clearTimeout(recordTimer);
  recordTimer = setTimeout(() => {
    app.history.record(undoState());
    updateUndoButtons();
  }, 250);
}

function updateUndoButtons() {
  $('undo').disabled = !app.history.canUndo();
  $('redo').disabled = !app.history.canRedo();
}

function restore(state) {
  if (!state) return;
  clearTimeout(recordTimer);
  app.scene = { ...state, image: { ...app.scene.image, ...state.image } };
  app.pendingAutoContrast = false;
  app.pendingRescale = false;
  updateBox();
  clearErrors();
  syncControls();
  change(clone(app.scene));
  updateUndoButtons();
}
const undo = () => restore(app.history.undo());
const redo = () => restore(app.history.redo());

// ---- histograms ----------------------------------------------------------------------------

// What the histogram depends on, as the server holds it.
function histogramKey() {
  const s = app.scheduler ? app.scheduler.accepted : app.scene;
  return JSON.stringify([s.volume, s.transfer?.chain || [], (s.channels || []).map((c) => c.chain || [])]);
}

async function refreshHistogram() {
  app.histogramKey = histogramKey();
  try {
    const h = await api.histogram(app.sessionId);
    app.histogram = readHistogram(h);
    tf.setHistogram(app.histogram);
    $('hist-range').textContent = `${show(app.histogram.lo)} … ${show(app.histogram.hi)}`;
    const times = h.stage_ms ?? (h.stages && h.stages.map((s) => s.ms ?? s.compute_ms));
    if (times) {
      chain.setTimes(times);
      // The line sums the stage times shown beside the stages, so the two always agree.
      const ran = times.filter(Number.isFinite);
      const total = ran.reduce((a, b) => a + b, 0);
      $('chain-ms').textContent = ran.length ? `chain: ${total.toFixed(total < 10 ? 1 : 0)} ms for ${ran.length} stage${ran.length > 1 ? 's' : ''}` : '';
    }
    return app.histogram;
  } catch (err) {
    showError(err);
    return null;
  }
}

async function refreshBoundary() {
  $('bh-status').textContent = 'detecting…';
  try {
    // In a composite, the boundaries of the first visible channel.
    const entry = composite() ? Math.max(0, app.scene.channels.findIndex((c) => c.visible !== false)) : undefined;
    const answer = await api.boundaryHistogram(app.sessionId, entry);
    // One click: that value as a lit surface (the contract's default light when shading is off).
    const isos = showBoundary($('bh-canvas'), $('iso-buttons'), answer, (v, add) => {
      const iso = app.scene.render.iso;
      const shown = add && app.scene.render.mode === 'isosurface' && Array.isArray(iso) ? iso.map((x) => x.value) : [];
      setRender({ mode: 'isosurface', iso: surfaces([...new Set([...shown, v])]) });
      syncControls();
    });
    const of = entry === undefined ? '' : ` in channel ${app.scene.channels[entry].channel ?? entry}`;
    $('bh-status').textContent = (isos.length ? `${isos.length} iso-value${isos.length > 1 ? 's' : ''} found` : 'no boundary found') + of;
  } catch (err) {
    $('bh-status').textContent = '';
    showError(err);
  }
}

// Iso-surfaces at `values` (CONTRACT render.iso), each in its own colour (in the order they were
// chosen, so adding one keeps the others' colours); one is opaque; of several, the highest value
// (the innermost of a bright specimen) is opaque and the outer ones translucent, so that they do
// not hide it.
const ISO_COLORS = [[1, 0.85, 0.7], [0.45, 0.8, 1], [0.6, 1, 0.55], [1, 0.55, 0.9]];
function surfaces(values) {
  const top = Math.max(...values);
  return values.map((value, i) => ({ value, color: ISO_COLORS[i % ISO_COLORS.length], opacity: value === top ? 1 : 0.35 }));
}

// The data range for parameter sliders: the histogram's, else the type's.
function dataRange() {
  if (app.histogram) return [app.histogram.lo, app.histogram.hi];
  const v = volumeEntry(app.scene.volume.path);
  return v && v.type === 'uint16' ? [0, 65535] : [0, 255];
}

function setColormap(map) {
  tf.setColormap(map);
  $('preset-select').value = presetOf(map);
  setTransfer({ colormap: map });
}

// Sets a ramp over the histogram's 1st..99.5th percentiles (the whole range when they meet:
// mostly empty volumes) with at least 0.2 opacity, so that it always gives a visible image;
// false when there is no histogram.
function autoContrast() {
  const h = app.histogram;
  if (!h) return false;
  let lo = percentile(h, 0.01);
  let hi = percentile(h, 0.995);
  if (!(hi - lo > 1e-3 * (h.hi - h.lo))) [lo, hi] = [h.lo, h.hi];
  const alpha = Math.max(0.2, ...app.scene.transfer.colormap.map((p) => p[4]));
  const preset = $('preset-select').value;
  setColormap(ramp(PRESETS[preset] ? preset : 'grey', lo, hi > lo ? hi : lo + 1, alpha));
  return true;
}

// The colour map moved linearly from the value range `a` to `b`, so that the picture stays when
// a stage rescales the data (window / level maps it onto [0, 1], gradient magnitude shrinks it);
// null when the range stayed about the same (a smoothing stage trims its noise peaks: within a
// factor of 2 and overlapping by half), where the map written for the data still applies.
function rescaled(map, a, b) {
  const span = a.hi - a.lo;
  const k = (b.hi - b.lo) / span;
  const overlap = Math.min(a.hi, b.hi) - Math.max(a.lo, b.lo);
  if (k > 0.5 && k < 2 && overlap > 0.5 * span) return null;
  return map.map(([v, ...rest]) => [+(b.lo + (v - a.lo) * k).toPrecision(6), ...rest]);
}

// ---- panels --------------------------------------------------------------------------------

const tf = new TransferEditor($('tf-canvas'), {
  onChange: (colormap, opts) => {
    $('preset-select').value = presetOf(colormap);
    setTransfer({ colormap }, opts);
  },
  onSelect: (p) => {
    $('tf-point').disabled = !p;
    clearField('point.value');
    clearField('point.alpha');
    if (!p) return;
    $('pt-value').value = +p[0].toPrecision(6);
    $('pt-alpha').value = +p[4].toFixed(3);
    $('pt-color').value = toHex(p.slice(1, 4));
  },
});

const chain = new ChainEditor($('chain-list'), {
  onChange: (c) => {
    // The frame waits for the new histogram: a stage that moves the value range (window / level)
    // gets its colour map rescaled first, so no black frame is shown.
    app.pendingRescale = true;
    setTransfer({ chain: c }, { frame: false });
  },
  range: dataRange,
});

// The values a stored integer sample can take, for a volume of that type (float: unknown).
const STORED = { uint8: { min: 0, max: 255, bits: 8 }, uint16: { min: 0, max: 65535, bits: 16 } };

const channelsPanel = new ChannelsPanel($('channel-list'), {
  onChange: (channels) => change({ channels: clone(channels) }),
  onError: (field, message) => showMessage(field, message, '', { local: true }),
  onClear: clearField,
  // A channel's own chain may move its values anywhere (window / level maps them onto [0, 1]).
  allowed: (c) => (c.chain?.length ? null : STORED[volumeEntry(app.scene.volume.path)?.type] || null),
});

// The composite's channels for a volume that shows one channel now: the ones shown before, else
// each channel in its listed colour over the data range.
function compositeChannels() {
  if (app.lastChannels && app.lastChannels.length === channelCount()) return clone(app.lastChannels);
  const colors = volumeEntry(app.scene.volume.path)?.channel_colors || [];
  const [lo, hi] = dataRange();
  return Array.from({ length: channelCount() }, (_, i) => ({
    channel: i, visible: true, colormap: windowMap({ color: colors[i] || [1, 1, 1], lo, hi, opacity: 0.3 }) }));
}

// Switches between the composite ('all') and one channel alone with the transfer-function editor.
function selectChannel(which) {
  if (which === 'all') {
    change({ channels: compositeChannels() });
  } else {
    if (composite()) app.lastChannels = clone(app.scene.channels);
    app.pendingAutoContrast = true;
    change({ channels: [], volume: { ...app.scene.volume, channel: Number(which) }, transfer: app.scene.transfer }, { frame: false });
  }
  syncControls();
}

const SHADING = { ambient: 0.3, diffuse: 0.7, specular: 0.2, shininess: 16 }; // the contract's example light

// The shading the light sliders describe, or null when lighting is off.
function shadingOfControls() {
  if (!$('shading').checked) return null;
  const v = (id) => Number($(id).value);
  return { ...SHADING, ...(app.scene.render.shading || {}), ambient: v('sh-ambient'), diffuse: v('sh-diffuse'), specular: v('sh-specular') };
}

// The six clip sliders (x, y, z min and max in world units over the volume's box).
function fillClip() {
  const root = $('clip-sliders');
  const box = app.scene.clip?.box || [app.box.lo, app.box.hi];
  root.replaceChildren();
  for (const [k, axis] of ['x', 'y', 'z'].entries()) {
    for (const [end, word] of [[0, 'min'], [1, 'max']]) {
      const lo = app.box.lo[k];
      const hi = app.box.hi[k];
      const input = Object.assign(document.createElement('input'), {
        type: 'range', id: `clip-${axis}-${word}`, min: String(lo), max: String(hi), step: String((hi - lo) / 100 || 1),
        value: String(box[end][k]), disabled: !$('clip-on').checked });
      input.setAttribute('aria-label', `Clip ${axis} ${word}`);
      const shown = Object.assign(document.createElement('span'), { className: 'muted small', textContent: show(Number(input.value)) });
      input.addEventListener('input', () => (shown.textContent = show(Number(input.value))));
      input.addEventListener('change', sendClip);
      const label = Object.assign(document.createElement('label'), { htmlFor: input.id, textContent: `${axis} ${word}` });
      const row = document.createElement('div');
      row.className = 'row';
      row.append(label, input, shown);
      root.append(row);
    }
  }
  $('clip-range').textContent = `box ${app.box.hi.map((x) => show(x)).join(' × ')}`;
}

// Sends the clip box of the sliders (a slider pushed past its partner moves the partner along).
function sendClip() {
  if (!$('clip-on').checked) return change({ clip: { ...(app.scene.clip || {}), box: null } });
  const lo = [];
  const hi = [];
  for (const [k, axis] of ['x', 'y', 'z'].entries()) {
    const a = Number($(`clip-${axis}-min`).value);
    const b = Number($(`clip-${axis}-max`).value);
    lo[k] = Math.min(a, b);
    hi[k] = Math.max(a, b);
  }
  change({ clip: { ...(app.scene.clip || {}), box: [lo, hi] } });
}

// A slider and its number field as one control; commit(value) when settled with a value that
// passes `spec` (checkNumber), else the reason is shown beside it and nothing is sent.
function bindPair(rangeId, numId, field, spec, commit) {
  const r = $(rangeId);
  const n = $(numId);
  r.addEventListener('input', () => (n.value = r.value));
  r.addEventListener('change', () => {
    n.value = r.value;
    clearField(field);
    commit(Number(r.value));
  });
  n.addEventListener('change', () => {
    const v = readNumber(n, field, spec);
    if (v === null) return;
    r.value = v;
    commit(v);
  });
}

// The methods of /healthz in plain words; "GPU" only where the GL renderer is a real one.
function methodWords(method) {
  const renderer = app.health?.gl_renderer || '';
  const software = !renderer || /llvmpipe|softpipe|swrast|software|lavapipe|swiftshader|fake/i.test(renderer);
  const gl = software ? 'OpenGL drawn in software by the processor (this server has no graphics card)' : `on the GPU (${renderer})`;
  const words = {
    auto: ['Automatic', 'the fastest method that stays accurate on this server (measured once)'],
    slices2d: ['Texture slices', `the paper's method: stacks of 2-D texture slices, ${gl}`],
    slices3d: ['3-D texture slices', `planes facing you through a 3-D texture, ${gl}`],
    raycast: ['Ray casting', `rays through a 3-D texture, sharp on thin structures, ${gl}`],
    shearwarp: ['Shear-warp', 'fast slice compositing on the processor (CPU)'],
    reference: ['Reference (slow)', 'exact, on the processor: for checking the other methods (CPU)'],
  };
  return words[method] || [method, ''];
}

function fillMethods() {
  const methods = [...(app.health?.methods || ['auto'])];
  if (!methods.includes(app.scene.render.method)) methods.push(app.scene.render.method);
  methods.sort((a, b) => (a === 'auto' ? -1 : b === 'auto' ? 1 : 0));
  $('method-select').replaceChildren(...methods.map((m) => {
    const [name, about] = methodWords(m);
    return Object.assign(new Option(`${name} (${m})`, m), { title: about });
  }));
}

const MODE_ABOUT = {
  composite: '',
  mip: 'The brightest value along each ray; its brightness follows the opacity curve: raise the curve’s right end for a brighter picture.',
  minip: 'The darkest value along each ray (per channel, channels added).',
  average: 'The mean value along each ray inside the box (per channel, channels added).',
  isosurface: 'Lit surfaces where the data crosses the iso values, at the exact crossing.',
  iso: 'A band of voxels around the iso values.',
  boundary: 'Only voxels at boundaries between materials.',
};

function fillVolumes() {
  const sel = $('volume-select');
  const paths = app.volumes.map((v) => v.path ?? v.name);
  if (!paths.includes(app.scene.volume.path)) paths.unshift(app.scene.volume.path);
  sel.replaceChildren(...paths.map((p) => new Option(p, p)));
}

// Puts every control in step with app.scene (after loading, a link, undo or a volume change).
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
    if ((v.times ?? 1) > 1) rows.push(['time points', String(v.times)]);
    // What the loader assumed or converted (guessed spacing, types, NaNs): worth reading.
    if (v.notes?.length) rows.push(['notes', v.notes.map(plainWords).join('; ')]);
    for (const [k, val] of rows) info.append(Object.assign(document.createElement('dt'), { textContent: k }),
      Object.assign(document.createElement('dd'), { textContent: val }));
  }
  const spacing = spacingOf(v);
  for (const [k, axis] of ['x', 'y', 'z'].entries()) $(`spacing-${axis}`).value = String(+spacing[k].toPrecision(6));
  $('spacing-label').textContent = `Voxel size${v?.unit ? ` (${v.unit})` : ''}`;
  $('spacing-file').hidden = !s.volume.spacing;
  const times = (v && v.times) || 1;
  $('time-row').hidden = times <= 1;
  $('time').max = String(times - 1);
  $('time').value = String(s.volume.time ?? 0);
  $('time-out').textContent = `${(s.volume.time ?? 0) + 1} of ${times}`;
  const channels = (v && v.channels) || 1;
  const all = channels > 1 ? [new Option('all (colour composite)', 'all')] : [];
  $('channel-select').replaceChildren(...all, ...Array.from({ length: channels }, (_, i) => new Option(`channel ${i}`, String(i))));
  $('channel-select').value = composite() ? 'all' : String(s.volume.channel ?? 0);
  $('channels-panel').hidden = !composite();
  $('tf-panel').hidden = $('chain-panel').hidden = composite();
  channelsPanel.set(s.channels);
  const shading = s.render.shading;
  $('shading').checked = !!shading;
  $('shading-params').disabled = !shading;
  for (const k of ['ambient', 'diffuse', 'specular']) $(`sh-${k}`).value = String((shading || SHADING)[k]);
  $('ov-scale-bar').checked = !!s.image.scale_bar;
  $('ov-axes').checked = !!s.image.axes;
  $('ov-box').checked = !!s.image.box;
  $('clip-on').checked = !!s.clip?.box;
  fillClip();
  $('volume-title').textContent = s.volume.path;
  fillMethods();
  $('method-select').value = s.render.method;
  $('method-about').textContent = methodWords(s.render.method)[1];
  $('mode-select').value = s.render.mode;
  $('mode-about').textContent = MODE_ABOUT[s.render.mode] || '';
  const iso = s.render.iso;
  $('iso-values').value = (Array.isArray(iso) ? iso.map((x) => x.value) : iso?.values || []).join(', ');
  $('projection-select').value = s.camera.projection || 'perspective';
  const persp = (s.camera.projection || 'perspective') === 'perspective';
  $('fov').value = $('fov-num').value = Math.round(s.camera.fov_y_deg ?? 30);
  $('fov').disabled = $('fov-num').disabled = !persp;
  $('smooth').value = $('smooth-num').value = Math.round(1000 / (s.session?.motion_budget_ms ?? 33));
  $('quality').value = $('quality-num').value = s.image.quality ?? 90;
  const slices = String(s.render.slices ?? 0);
  if (![...$('slices').options].some((o) => o.value === slices)) $('slices').append(new Option(`${slices} layers`, slices));
  $('slices').value = slices;
  const target = String(s.render.target_db ?? 40);
  if (![...$('target-db').options].some((o) => o.value === target)) $('target-db').append(new Option(`${target} dB`, target));
  $('target-db').value = target;
  $('background').value = toHex(s.render.background || [0, 0, 0]);
  tf.setColormap(s.transfer.colormap);
  $('preset-select').value = presetOf(s.transfer.colormap);
  chain.setChain(s.transfer.chain || []);
}

// The rendering a newly opened volume starts from: the method, background, lighting and a mode
// such as MIP stay (they are the user's way of looking); iso values, chosen in the previous
// volume's data units, go, and with them a mode drawn from them.
function freshRender(render) {
  const { iso, ...rest } = render;
  const byValue = ['isosurface', 'iso', 'boundary'].includes(render.mode);
  return { ...rest, mode: byValue ? 'composite' : render.mode, iso: { values: [] } };
}

// Switches to another volume: it starts from its own defaults (no chain, colour map, iso value,
// clip box or message of the previous one), the view resets and auto-contrast follows its first
// histogram. A volume of several channels opens as the server's default composite (its answer is
// read back; sending `transfer` with it would keep the server from choosing the channels, so the
// previous chain is dropped once they are in: adoptServerChannels).
function selectVolume(path) {
  const many = (volumeEntry(path)?.channels || 1) > 1;
  app.scene.volume = many ? { path, time: 0 } : { path, channel: 0, time: 0 };
  app.scene.channels = [];
  app.scene.transfer = defaultScene().transfer;
  app.scene.render = freshRender(app.scene.render);
  app.lastChannels = null;
  app.scene.clip = { ...(app.scene.clip || {}), box: null };
  $('upload-status').textContent = '';
  $('chain-ms').textContent = '';
  updateBox();
  app.pendingAutoContrast = !many;
  app.serverChannels = many;
  const { volume, render, clip, transfer } = app.scene;
  const camera = cam.rounded(homeCamera());
  change(many ? { volume, camera, clip, render } : { volume, camera, channels: [], clip, render, transfer }, { frame: false });
  syncControls();
}

// Sends the voxel size of the three fields (volume.spacing; the file's own: none), or `null` for
// the file's; the box, so the view and the clip box, follow it.
function sendSpacing(own) {
  let spacing = null;
  if (!own) {
    spacing = [];
    for (const axis of ['x', 'y', 'z']) {
      const value = readNumber($(`spacing-${axis}`), 'volume.spacing', { label: `Voxel size along ${axis}`, min: 0, minOpen: true });
      if (value === null) return;
      spacing.push(value);
    }
    const file = volumeEntry(app.scene.volume.path)?.spacing;
    if (file && spacing.every((x, k) => x === file[k])) spacing = null;
  }
  const { spacing: old, ...volume } = app.scene.volume;
  if (JSON.stringify(old ?? null) === JSON.stringify(spacing)) return;
  app.scene.volume = spacing ? { ...volume, spacing } : volume;
  app.scene.clip = { ...(app.scene.clip || {}), box: null };
  updateBox();
  change({ volume: { ...volume, spacing }, camera: cam.rounded(homeCamera()), clip: app.scene.clip });
  syncControls();
}

// Takes the channels the server chose (a new session or volume) into the scene and the panel.
async function adoptServerChannels() {
  app.serverChannels = false;
  const held = await api.getSession(app.sessionId);
  app.scene.channels = held.channels || [];
  app.scheduler.accepted.channels = clone(app.scene.channels);
  app.scheduler.rendered.channels = clone(app.scene.channels);
  // The previous volume's chain, unused under the channels, must not come back with a channel
  // shown alone: the server drops it too.
  if (held.transfer?.chain?.length) change({ transfer: app.scene.transfer }, { frame: false });
  syncControls();
}

// Uploads a file from the user's computer and opens it.
async function upload(file) {
  const bar = $('upload-progress');
  const status = $('upload-status');
  clearField('file');
  bar.hidden = false;
  bar.value = 0;
  status.textContent = `sending ${file.name}…`;
  try {
    const entry = await uploadVolume(file, {
      onProgress: (p) => {
        bar.value = p;
        status.textContent = p < 1 ? `sending ${file.name}: ${Math.round(p * 100)}%` : `reading ${file.name}…`;
      },
    });
    app.volumes = await api.volumes();
    fillVolumes();
    selectVolume(entry.name);
    status.textContent = `opened ${entry.name} (${(entry.dims || []).join(' × ')})`;
  } catch (err) {
    status.textContent = '';
    const why = plainReason(err.message);
    const text = err.code === 'bad_file' ? `“${file.name}” cannot be opened as a volume: ${why}` : `“${file.name}” was not uploaded: ${why}`;
    showMessage('file', text, `${err.field}: ${err.message}`);
  } finally {
    bar.hidden = true;
  }
}

// Snapshot size: the view's shape unless the user unticks it.
function snapToView(changed) {
  if (!$('snap-view').checked) return;
  const [vw, vh] = viewer.size();
  const w = $('snap-w');
  const h = $('snap-h');
  if (changed === 'h') w.value = Math.max(16, Math.round((Number(h.value) * vw) / vh));
  else if (changed === 'w') h.value = Math.max(16, Math.round((Number(w.value) * vh) / vw));
  else [w.value, h.value] = [vw, vh];
}

function toggleHelp(show = $('help').hidden) {
  $('help').hidden = !show;
  $('help-toggle').setAttribute('aria-expanded', String(show));
}

function wirePanels() {
  $('volume-select').addEventListener('change', () => selectVolume($('volume-select').value));
  // Another time point of the same volume: only volume.time changes (channels, colour maps and
  // chains stay, so a time series is compared under one classification).
  $('time').addEventListener('input', () => {
    const times = Number($('time').max) + 1;
    $('time-out').textContent = `${Number($('time').value) + 1} of ${times}`;
  });
  $('time').addEventListener('change', () => change({ volume: { ...app.scene.volume, time: Number($('time').value) } }));
  $('channel-select').addEventListener('change', () => selectChannel($('channel-select').value));
  for (const axis of ['x', 'y', 'z']) $(`spacing-${axis}`).addEventListener('change', () => sendSpacing(false));
  $('spacing-file').addEventListener('click', () => sendSpacing(true));
  const sendShading = () => {
    setRender({ shading: shadingOfControls() });
    $('shading-params').disabled = !$('shading').checked;
  };
  $('shading').addEventListener('change', sendShading);
  for (const k of ['ambient', 'diffuse', 'specular']) $(`sh-${k}`).addEventListener('change', sendShading);
  for (const [id, key] of [['ov-scale-bar', 'scale_bar'], ['ov-axes', 'axes'], ['ov-box', 'box']]) {
    $(id).addEventListener('change', () => change({ image: { ...app.scene.image, [key]: $(id).checked } }));
  }
  $('clip-on').addEventListener('change', () => {
    fillClip();
    sendClip();
  });
  $('upload-open').addEventListener('click', () => $('upload-input').click());
  $('upload-input').addEventListener('change', () => {
    const f = $('upload-input').files[0];
    $('upload-input').value = '';
    if (f) upload(f);
  });
  $('method-select').addEventListener('change', () => {
    $('method-about').textContent = methodWords($('method-select').value)[1];
    setRender({ method: $('method-select').value });
  });
  $('mode-select').addEventListener('change', () => {
    const mode = $('mode-select').value;
    $('mode-about').textContent = MODE_ABOUT[mode] || '';
    const iso = app.scene.render.iso;
    if (mode !== 'isosurface' || Array.isArray(iso)) return setRender({ mode });
    // Iso-surfaces need values: the field's, else the middle of the histogram's bulk.
    const typed = iso?.values?.length ? iso.values : null;
    const h = app.histogram;
    const mid = h ? +((percentile(h, 0.01) + percentile(h, 0.995)) / 2).toPrecision(4) : dataRange()[1] / 2;
    setRender({ mode, iso: surfaces(typed || [mid]) });
    syncControls();
  });
  $('iso-values').addEventListener('change', () => {
    const r = checkList($('iso-values').value, { label: 'An iso value' });
    if (r.error) return showMessage('render.iso', r.error, '', { local: true });
    clearField('render.iso');
    // In iso-surface mode the values are surfaces; otherwise the iso band's values.
    const band = Array.isArray(app.scene.render.iso) ? {} : app.scene.render.iso || {};
    setRender({ iso: app.scene.render.mode === 'isosurface' ? surfaces(r.value) : { ...band, values: r.value } });
  });
  $('projection-select').addEventListener('change', () => {
    setCamera(cam.withProjection(cam.explicitCamera(app.box, app.scene.camera), $('projection-select').value));
    syncControls();
  });
  bindPair('fov', 'fov-num', 'camera.fov_y_deg', { label: 'Field of view', min: 1, max: 179, unit: '°' },
    (deg) => setCamera({ ...cam.explicitCamera(app.box, app.scene.camera), fov_y_deg: deg }));
  // Smoothness is the session's frame-time budget (docs/api.md) said as frames per second.
  bindPair('smooth', 'smooth-num', 'session.motion_budget_ms', { label: 'Smoothness while moving', min: 5, max: 60, integer: true, unit: ' frames/s' },
    (fps) => change({ session: { motion_budget_ms: Math.round(1000 / fps) } }));
  bindPair('quality', 'quality-num', 'image.quality', { label: 'JPEG quality', min: 1, max: 100, integer: true },
    (q) => change({ image: { ...app.scene.image, quality: q } }));
  $('slices').addEventListener('change', () => setRender({ slices: Number($('slices').value) }));
  $('target-db').addEventListener('change', () => setRender({ target_db: Number($('target-db').value) }));
  $('background').addEventListener('input', () => setRender({ background: fromHex($('background').value) }));

  $('hist-scale').addEventListener('change', () => tf.setLog($('hist-scale').value === 'log'));
  $('preset-select').replaceChildren(...Object.keys(PRESETS).map((p) => new Option(p, p)), new Option('custom', 'custom'));
  $('preset-select').addEventListener('change', () => {
    const name = $('preset-select').value;
    if (PRESETS[name]) setColormap(recolor(app.scene.transfer.colormap, name));
  });
  $('auto-contrast').addEventListener('click', autoContrast);
  $('pt-value').addEventListener('change', () => {
    const [lo, hi] = tf.neighbours();
    const r = checkNumber($('pt-value').value, { label: 'Value', min: lo, max: hi }, $('pt-value').validity.badInput);
    if (r.error) return showMessage('point.value', `${r.error} A point stays between its neighbours.`, '', { local: true });
    clearField('point.value');
    tf.editSelected({ 0: r.value });
  });
  $('pt-alpha').addEventListener('change', () => {
    const v = readNumber($('pt-alpha'), 'point.alpha', { label: 'Opacity', min: 0, max: 1 });
    if (v !== null) tf.editSelected({ 4: v });
  });
  $('pt-color').addEventListener('input', () => {
    const [r, g, b] = fromHex($('pt-color').value);
    tf.editSelected({ 1: r, 2: g, 3: b });
  });
  $('pt-remove').addEventListener('click', () => tf.removeSelected());

  $('op-select').replaceChildren(...Object.entries(OPERATORS).map(([op, o]) => new Option(o.label, op)));
  $('op-add').addEventListener('click', () => chain.add($('op-select').value));
  $('bh-refresh').addEventListener('click', refreshBoundary);

  $('snap-w').addEventListener('change', () => snapToView('w'));
  $('snap-h').addEventListener('change', () => snapToView('h'));
  $('snap-view').addEventListener('change', () => snapToView(''));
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

  $('undo').addEventListener('click', undo);
  $('redo').addEventListener('click', redo);
  $('reset-view').addEventListener('click', () => setCamera(homeCamera()));
  $('help-toggle').addEventListener('click', () => toggleHelp());
  window.addEventListener('keydown', (e) => {
    // Text fields keep their own undo and their own '?'.
    const typing = e.target instanceof HTMLElement && e.target.matches('input:not([type=range]):not([type=checkbox]), textarea, select');
    if (typing) return;
    const key = e.key.toLowerCase();
    if ((e.ctrlKey || e.metaKey) && (key === 'z' || key === 'y')) {
      e.preventDefault();
      if (key === 'y' || e.shiftKey) redo();
      else undo();
    } else if (e.key === '?') {
      toggleHelp();
    } else if (e.key === 'Escape') {
      toggleHelp(false);
    }
  });

  // Files dropped onto the view are uploaded.
  const view = $('viewer');
  const hasFiles = (e) => [...(e.dataTransfer?.types || [])].includes('Files');
  view.addEventListener('dragover', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    $('drop-zone').hidden = false;
  });
  view.addEventListener('dragleave', (e) => {
    if (!view.contains(e.relatedTarget)) $('drop-zone').hidden = true;
  });
  view.addEventListener('drop', (e) => {
    e.preventDefault();
    $('drop-zone').hidden = true;
    const f = e.dataTransfer?.files[0];
    if (f) upload(f);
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

// The snapshot size fields, checked; null (and a message beside them) when one does not pass.
function snapshotSize() {
  const w = readNumber($('snap-w'), 'image.width', { label: 'Width', min: 16, max: 4096, integer: true, unit: ' px' });
  const h = w === null ? null : readNumber($('snap-h'), 'image.width', { label: 'Height', min: 16, max: 4096, integer: true, unit: ' px' });
  return h === null ? null : [w, h];
}

async function snapshot() {
  const size = snapshotSize();
  if (!size) return;
  const [width, height] = size;
  $('snapshot').disabled = true;
  try {
    const f = await api.render({ ...statelessScene(), image: { ...app.scene.image, width, height, format: 'png' } });
    offerDownload(f.blob, `ivie-${app.scene.volume.path.replace(/\W+/g, '_')}-${width}x${height}.png`);
  } catch (err) {
    showError(err);
  } finally {
    $('snapshot').disabled = false;
  }
}

async function movie() {
  const size = snapshotSize();
  const n = size && readNumber($('movie-frames'), 'movie', { label: 'Frames', min: 2, max: 720, integer: true });
  const fps = n && readNumber($('movie-fps'), 'movie', { label: 'Frames per second', min: 1, max: 60, integer: true });
  if (!fps) return;
  const [width, height] = size;
  const current = cam.explicitCamera(app.box, app.scene.camera);
  const status = $('movie-status');
  const kind = $('movie-kind').value;
  let cameras;
  let times = null;
  try {
    if (kind.startsWith('time')) times = timeSteps(volumeEntry(app.scene.volume.path)?.times || 1, n);
    cameras = kind === 'path' ? viewsPath(app.views, n)
      : kind === 'time' ? Array.from({ length: n }, () => current) : orbitPath(current, n);
  } catch (err) {
    status.textContent = err.message;
    return;
  }
  app.movieAbort = new AbortController();
  $('movie-make').disabled = true;
  $('movie-cancel').disabled = false;
  try {
    const out = await makeMovie({
      scene: statelessScene(), cameras: cameras.map((c) => cam.rounded(c)), times, width, height,
      format: $('movie-format').value, fps, signal: app.movieAbort.signal,
      onProgress: (p, text) => {
        $('movie-progress').value = p;
        status.textContent = text;
      },
    });
    offerDownload(out.blob, out.name);
    status.textContent = `${out.frames} frames, ${(out.blob.size / 1024).toFixed(0)} KiB`;
  } catch (err) {
    if (err instanceof api.ApiError) showError(err);
    else status.textContent = err.name === 'AbortError' ? 'cancelled' : `The movie could not be made: ${err.message}`;
  } finally {
    $('movie-make').disabled = false;
    $('movie-cancel').disabled = true;
    app.movieAbort = null;
  }
}

// ---- session and frames --------------------------------------------------------------------

async function onPatched(patch) {
  clearErrors(Object.keys(patch));
  if (app.serverChannels && patch.volume) {
    await adoptServerChannels();
    app.histogramKey = '';
  }
  recordSoon();
  // A new histogram only when the server's volume or chain changed (not for colour-map edits).
  const moved = histogramKey() !== app.histogramKey;
  if (!moved) {
    // A volume or chain sent again unchanged: no new histogram, but the frame it holds back.
    if ((patch.volume || patch.transfer) && (app.pendingAutoContrast || app.pendingRescale)) {
      app.pendingAutoContrast = app.pendingRescale = false;
      app.scheduler.still();
    }
    return;
  }
  const before = app.histogram;
  const h = await refreshHistogram();
  if (app.pendingAutoContrast) {
    app.pendingAutoContrast = false;
    if (autoContrast()) return;
  } else if (app.pendingRescale) {
    app.pendingRescale = false;
    const map = before && h && rescaled(app.scene.transfer.colormap, before, h);
    if (map) {
      setColormap(map);
      return;
    }
  }
  app.scheduler.still();
}

async function openSession() {
  // The server's default channels: a scene without its own transfer, channels or channel.
  const { transfer, channels, ...bare } = clone(app.scene);
  app.sessionId = await api.createSession(app.serverChannels ? { ...bare, volume: { path: bare.volume.path, time: bare.volume.time ?? 0 } } : app.scene);
  app.scheduler = new FrameScheduler({
    sessionId: app.sessionId,
    accepted: app.scene,
    onFrame: (f, motion) => {
      app.lastFrame = f;
      viewer.show(f, motion);
      if (!motion) refreshSlicesSoon();
      clearGlobalError();
      setConnection('ok', 'connected');
    },
    onError: async (err) => {
      if ((err.status === 404 && (!err.field || err.field === 'id')) || err.code === 'session_lost') {
        // The session is gone (it expired, its server restarted, or a balancer lost its server:
        // session_lost, docs/deploy.md): open a new one on the same scene.
        await openSession();
        return;
      }
      if (err.status === 0) setConnection('bad', 'server unreachable');
      showError(err);
    },
    // The server refused a section: the last accepted one is in force again (and shown), the
    // reason beside its control; everything else went through.
    onRejected: (section, value, err) => {
      app.scene[section] = value;
      if (section === 'volume') updateBox();
      syncControls();
      showError(err);
    },
    onPatched: (patch) => {
      app.work = onPatched(patch);
    },
  });
  if (app.serverChannels) await adoptServerChannels();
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
  app.history.record(undoState());
  updateUndoButtons();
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
    snapToView('');
    if (width === app.scene.image.width && height === app.scene.image.height) return;
    app.scene.image = { ...app.scene.image, width, height };
    if (app.scheduler) change({ image: app.scene.image });
  },
});

// Applies the scene part of a link (#scene=...) over the defaults; the image keeps this window's
// size.
function sceneFromLink() {
  const part = sceneFromHash(location.hash);
  if (!part) return null;
  const s = withDefaults(part);
  const { width, height, format } = app.scene.image;
  s.image = { ...s.image, width, height, format };
  return s;
}

async function start() {
  watchAccess();
  wirePanels();
  try {
    app.health = await api.health();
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
  snapToView('');
  app.pendingAutoContrast = true;
  try {
    const linked = sceneFromLink();
    if (linked) {
      app.scene = linked;
      app.pendingAutoContrast = false;
    }
    // Several channels and no link: the server's composite, not a grey ramp over channel 0.
    if (!linked && (volumeEntry(app.scene.volume.path)?.channels || 1) > 1) {
      app.serverChannels = true;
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
app.slices = slices;
app.tf = tf;
app.chain = chain;
start();
