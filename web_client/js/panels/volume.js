// The Volume panel: which volume and time point, its voxel size, and uploads (picker or drop).
// Depends on: state.js, panels/slices.js, api.js, camera.js, errors.js, scene.js, upload.js.
import * as api from '../api.js';
import * as cam from '../camera.js';
import { clearField, plainReason, plainWords, showMessage } from '../errors.js';
import { defaultScene } from '../scene.js';
import { $, app, change, homeCamera, readNumber, spacingOf, syncControls, volumeEntry } from '../state.js';
import { uploadVolume } from '../upload.js';
import { slices } from './slices.js';

export function updateBox() {
  const v = volumeEntry(app.scene.volume.path);
  if (v && v.dims) {
    app.box = cam.volumeBox(v.dims, spacingOf(v));
    slices.setVolume(v.dims);
  }
}

export function fillVolumes() {
  const sel = $('volume-select');
  const paths = app.volumes.map((v) => v.path ?? v.name);
  if (!paths.includes(app.scene.volume.path)) paths.unshift(app.scene.volume.path);
  sel.replaceChildren(...paths.map((p) => new Option(p, p)));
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

export function wire() {
  $('volume-select').addEventListener('change', () => selectVolume($('volume-select').value));
  // Another time point of the same volume: only volume.time changes (channels, colour maps and
  // chains stay, so a time series is compared under one classification).
  $('time').addEventListener('input', () => {
    const times = Number($('time').max) + 1;
    $('time-out').textContent = `${Number($('time').value) + 1} of ${times}`;
  });
  $('time').addEventListener('change', () => change({ volume: { ...app.scene.volume, time: Number($('time').value) } }));
  for (const axis of ['x', 'y', 'z']) $(`spacing-${axis}`).addEventListener('change', () => sendSpacing(false));
  $('spacing-file').addEventListener('click', () => sendSpacing(true));
  $('upload-open').addEventListener('click', () => $('upload-input').click());
  $('upload-input').addEventListener('change', () => {
    const f = $('upload-input').files[0];
    $('upload-input').value = '';
    if (f) upload(f);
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

export function sync() {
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
  $('volume-title').textContent = s.volume.path;
}
