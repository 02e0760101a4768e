// The Rendering panel: method, mode, iso values, lighting, overlays, camera and image settings.
// Depends on: state.js, camera.js, colormaps.js, errors.js, scene.js, validate.js.
import * as cam from '../camera.js';
import { percentile } from '../colormaps.js';
import { clearField, showMessage } from '../errors.js';
import { fromHex, toHex } from '../scene.js';
import { $, app, change, dataRange, readNumber, setCamera, setRender, syncControls } from '../state.js';
import { checkList } from '../validate.js';

// Iso-surfaces at `values` (CONTRACT render.iso), each in its own colour (in the order they were
// chosen, so adding one keeps the others' colours); one is opaque; of several, the highest value
// (the innermost of a bright specimen) is opaque and the outer ones translucent, so that they do
// not hide it.
const ISO_COLORS = [[1, 0.85, 0.7], [0.45, 0.8, 1], [0.6, 1, 0.55], [1, 0.55, 0.9]];
export function surfaces(values) {
  const top = Math.max(...values);
  return values.map((value, i) => ({ value, color: ISO_COLORS[i % ISO_COLORS.length], opacity: value === top ? 1 : 0.35 }));
}

const SHADING = { ambient: 0.3, diffuse: 0.7, specular: 0.2, shininess: 16 }; // the contract's example light

// The shading the light sliders describe, or null when lighting is off.
function shadingOfControls() {
  if (!$('shading').checked) return null;
  const v = (id) => Number($(id).value);
  return { ...SHADING, ...(app.scene.render.shading || {}), ambient: v('sh-ambient'), diffuse: v('sh-diffuse'), specular: v('sh-specular') };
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

export function wire() {
  const sendShading = () => {
    setRender({ shading: shadingOfControls() });
    $('shading-params').disabled = !$('shading').checked;
  };
  $('shading').addEventListener('change', sendShading);
  for (const k of ['ambient', 'diffuse', 'specular']) $(`sh-${k}`).addEventListener('change', sendShading);
  for (const [id, key] of [['ov-scale-bar', 'scale_bar'], ['ov-axes', 'axes'], ['ov-box', 'box']]) {
    $(id).addEventListener('change', () => change({ image: { ...app.scene.image, [key]: $(id).checked } }));
  }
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
}

export function sync() {
  const s = app.scene;
  const shading = s.render.shading;
  $('shading').checked = !!shading;
  $('shading-params').disabled = !shading;
  for (const k of ['ambient', 'diffuse', 'specular']) $(`sh-${k}`).value = String((shading || SHADING)[k]);
  $('ov-scale-bar').checked = !!s.image.scale_bar;
  $('ov-axes').checked = !!s.image.axes;
  $('ov-box').checked = !!s.image.box;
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
}
