// The top bar: undo and redo (the scene recorded once edits rest), the help card, Copy link, and
// their keys. Depends on: state.js, panels/volume.js (updateBox), errors.js, scene.js.
import { clearErrors } from '../errors.js';
import { clone, sceneToHash } from '../scene.js';
import { $, app, change, syncControls } from '../state.js';
import { updateBox } from './volume.js';

// ---- undo and redo -------------------------------------------------------------------------

// What undo restores: the scene without the image size (that follows the window).
export function undoState() {
  const { image, ...rest } = clone(app.scene);
  return { ...rest, image: { quality: image.quality, scale_bar: !!image.scale_bar, axes: !!image.axes, box: !!image.box } };
}

let recordTimer = 0;
// Records the scene once edits have rested for 250 ms (a drag or a slider is one step).
export function recordSoon() {
  clearTimeout(recordTimer);
  recordTimer = setTimeout(() => {
    app.history.record(undoState());
    updateUndoButtons();
  }, 250);
}

export function updateUndoButtons() {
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

// ---- help, link and keys -------------------------------------------------------------------

function toggleHelp(show = $('help').hidden) {
  $('help').hidden = !show;
  $('help-toggle').setAttribute('aria-expanded', String(show));
}

export function wire() {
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
}
