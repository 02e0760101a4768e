// The 3-D view: the Viewer on the scene's camera and image size, its Reset view button, and the
// snapshot size that follows its shape. Depends on: state.js, camera.js, viewer.js.
import * as cam from '../camera.js';
import { $, app, change, homeCamera, setCamera } from '../state.js';
import { Viewer } from '../viewer.js';

// Snapshot size: the view's shape unless the user unticks it.
export function snapToView(changed) {
  if (!$('snap-view').checked) return;
  const [vw, vh] = viewer.size();
  const w = $('snap-w');
  const h = $('snap-h');
  if (changed === 'h') w.value = Math.max(16, Math.round((Number(h.value) * vw) / vh));
  else if (changed === 'w') h.value = Math.max(16, Math.round((Number(w.value) * vh) / vw));
  else [w.value, h.value] = [vw, vh];
}

export const viewer = new Viewer($('viewer'), {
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

export function wire() {
  $('reset-view').addEventListener('click', () => setCamera(homeCamera()));
}
