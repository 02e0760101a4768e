// The Boundaries and iso layers panel: the boundary histogram and its one-click iso-surfaces.
// Depends on: state.js, render.js (surfaces), api.js, boundary.js, errors.js.
import * as api from '../api.js';
import { showBoundary } from '../boundary.js';
import { showError } from '../errors.js';
import { $, app, composite, setRender, syncControls } from '../state.js';
import { surfaces } from './render.js';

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

export function wire() {
  $('bh-refresh').addEventListener('click', refreshBoundary);
}
