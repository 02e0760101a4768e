// The page's shared state: the scene (`app`, window.ivie), how panels send changes, and the lookups
// and checks they share. Depends on: camera.js, errors.js, history.js, scene.js, validate.js.
import * as cam from './camera.js';
import { clearField, showMessage } from './errors.js';
import { History } from './history.js';
import { clone, defaultScene, sceneToHash } from './scene.js';
import { checkNumber } from './validate.js';

export const $ = (id) => document.getElementById(id);

// Everything the page knows; exposed as window.ivie for the browser tests and for debugging.
export const app = {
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
export const volumeEntry = (path) => app.volumes.find((v) => (v.path ?? v.name) === path);

// The voxel size in force: the scene's (volume.spacing), else the file's.
export const spacingOf = (v) => app.scene.volume.spacing || v?.spacing || [1, 1, 1];

// The volume's channel count (1 when the listing does not say).
export const channelCount = () => volumeEntry(app.scene.volume.path)?.channels || 1;
// True when the scene shows its volume's channels as a colour composite (scene `channels`).
export const composite = () => (app.scene.channels || []).length > 0;

// The default view of the current volume as an explicit camera (the arcball needs one).
export function homeCamera() {
  return cam.orbitCamera(app.box, { projection: app.scene.camera.projection || 'perspective' });
}

let urlTimer = 0;
// Applies scene sections locally and sends them; the URL follows shortly after. `frame: false`
// sends them without asking for a frame (the histogram answer asks for it, see onPatched).
export function change(sections, { motion = false, frame = true } = {}) {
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

export const setCamera = (c, opts) => change({ camera: cam.rounded(c) }, opts);
export const setRender = (part) => change({ render: { ...app.scene.render, ...part } });
export const setTransfer = (part, opts) => change({ transfer: { ...app.scene.transfer, ...part } }, opts);

// Checks a number field; shows the reason beside it and returns null when it does not pass.
export function readNumber(input, field, spec) {
  const r = checkNumber(input.value, spec, input.validity.badInput);
  if (r.error) {
    showMessage(field, r.error, '', { local: true });
    return null;
  }
  clearField(field);
  return r.value;
}

// The data range for parameter sliders: the histogram's, else the type's.
export function dataRange() {
  if (app.histogram) return [app.histogram.lo, app.histogram.hi];
  const v = volumeEntry(app.scene.volume.path);
  return v && v.type === 'uint16' ? [0, 65535] : [0, 255];
}

// What puts each panel's controls in step with app.scene, in the order main.js gives them.
const syncs = [];
export const onSync = (...fns) => syncs.push(...fns);

// Puts every control in step with app.scene (after loading, a link, undo or a volume change).
export function syncControls() {
  for (const sync of syncs) sync();
}
