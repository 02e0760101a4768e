// The Transfer function and Filter chain panels and the histogram they show, wired to the scene.
// Depends on: state.js, api.js, chain.js, colormaps.js, histogram.js, transfer.js, validate.js.
import * as api from '../api.js';
import { ChainEditor, OPERATORS } from '../chain.js';
import { percentile, PRESETS, presetOf, ramp, recolor } from '../colormaps.js';
import { clearField, showError, showMessage } from '../errors.js';
import { readHistogram } from '../histogram.js';
import { fromHex, toHex } from '../scene.js';
import { $, app, dataRange, readNumber, setTransfer } from '../state.js';
import { TransferEditor } from '../transfer.js';
import { checkNumber, show } from '../validate.js';

// ---- histograms ----------------------------------------------------------------------------

// What the histogram depends on, as the server holds it.
export function histogramKey() {
  const s = app.scheduler ? app.scheduler.accepted : app.scene;
  return JSON.stringify([s.volume, s.transfer?.chain || [], (s.channels || []).map((c) => c.chain || [])]);
}

export async function refreshHistogram() {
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

export function setColormap(map) {
  tf.setColormap(map);
  $('preset-select').value = presetOf(map);
  setTransfer({ colormap: map });
}

// Sets a ramp over the histogram's 1st..99.5th percentiles (the whole range when they meet:
// mostly empty volumes) with at least 0.2 opacity, so that it always gives a visible image;
// false when there is no histogram.
export function autoContrast() {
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
export function rescaled(map, a, b) {
  const span = a.hi - a.lo;
  const k = (b.hi - b.lo) / span;
  const overlap = Math.min(a.hi, b.hi) - Math.max(a.lo, b.lo);
  if (k > 0.5 && k < 2 && overlap > 0.5 * span) return null;
  return map.map(([v, ...rest]) => [+(b.lo + (v - a.lo) * k).toPrecision(6), ...rest]);
}

// ---- the editors ---------------------------------------------------------------------------

export const tf = new TransferEditor($('tf-canvas'), {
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

export const chain = new ChainEditor($('chain-list'), {
  onChange: (c) => {
    // The frame waits for the new histogram: a stage that moves the value range (window / level)
    // gets its colour map rescaled first, so no black frame is shown.
    app.pendingRescale = true;
    setTransfer({ chain: c }, { frame: false });
  },
  range: dataRange,
});

export function wire() {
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
}

export function sync() {
  const s = app.scene;
  tf.setColormap(s.transfer.colormap);
  $('preset-select').value = presetOf(s.transfer.colormap);
  chain.setChain(s.transfer.chain || []);
}
