// The boundary panel: the histogram of boundary voxels with the iso-values the server detected,
// and one button per value that renders that iso layer. Depends on: histogram.js.
import { drawBars, fitCanvas, readHistogram } from './histogram.js';

// The iso-values of a boundary-histogram answer, whatever the server calls the list.
export function isoValuesOf(answer) {
  const v = answer.iso_values ?? answer.isovalues ?? answer.iso ?? answer.values ?? answer.peaks ?? [];
  return v.map((x) => (typeof x === 'object' ? x.value : x)).filter(Number.isFinite);
}

// Draws the boundary histogram and its iso-values; onPick(value, add) runs when one is chosen
// (add: shift-click, to add the value to the surfaces shown).
export function showBoundary(canvas, buttons, answer, onPick) {
  const hist = readHistogram(answer.histogram ?? answer);
  const isos = isoValuesOf(answer);
  const { ctx, w, h } = fitCanvas(canvas);
  ctx.clearRect(0, 0, w, h);
  const x = (v) => 4 + ((v - hist.lo) / (hist.hi - hist.lo)) * (w - 8);
  drawBars(ctx, hist, x, 4, h - 4, true, 'rgba(120, 140, 165, 0.55)');
  ctx.strokeStyle = '#ffb347';
  ctx.setLineDash([3, 3]);
  for (const v of isos) {
    ctx.beginPath();
    ctx.moveTo(x(v) + 0.5, 2);
    ctx.lineTo(x(v) + 0.5, h - 2);
    ctx.stroke();
  }
  ctx.setLineDash([]);
  buttons.replaceChildren(...isos.map((v) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.textContent = `iso ${+v.toPrecision(4)}`;
    b.title = `Show the surface at ${v} (shift-click: add it to the surfaces shown)`;
    b.addEventListener('click', (e) => onPick(v, e.shiftKey));
    return b;
  }));
  return isos;
}
