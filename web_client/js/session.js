// The session: opens it on the scene (a link's, else the defaults), shows its frames, and follows
// each accepted patch (histogram, auto-contrast, undo). Depends on: state.js, frames.js, panels/.
import * as api from './api.js';
import * as cam from './camera.js';
import { clearErrors, clearGlobalError, showError } from './errors.js';
import { FrameScheduler } from './frames.js';
import { clone, sceneFromHash, sceneToHash, withDefaults } from './scene.js';
import { $, app, change, syncControls, volumeEntry } from './state.js';
import { adoptServerChannels } from './panels/channels.js';
import { refreshSlicesSoon } from './panels/slices.js';
import { recordSoon, undoState, updateUndoButtons } from './panels/topbar.js';
import { autoContrast, histogramKey, refreshHistogram, rescaled, setColormap } from './panels/transfer.js';
import { snapToView, viewer } from './panels/view.js';
import { fillVolumes, updateBox } from './panels/volume.js';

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

// Asks the server's health and volumes, takes the scene of a link, opens the session, and follows
// later links (hashchange); the panels are wired before (main.js).
export async function start() {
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
