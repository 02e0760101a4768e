// The Snapshot and movie panel: a PNG of the scene, saved views, and movies along camera paths.
// Depends on: state.js, panels/view.js, api.js, camera.js, errors.js, movie.js, scene.js.
import * as api from '../api.js';
import * as cam from '../camera.js';
import { showError } from '../errors.js';
import { makeMovie, orbitPath, timeSteps, viewsPath } from '../movie.js';
import { clone } from '../scene.js';
import { $, app, readNumber, volumeEntry } from '../state.js';
import { snapToView } from './view.js';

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

export function wire() {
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
}
