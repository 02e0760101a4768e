// The Clipping panel: six sliders for the clip box over the volume's box.
// Depends on: state.js, validate.js.
import { $, app, change } from '../state.js';
import { show } from '../validate.js';

// The six clip sliders (x, y, z min and max in world units over the volume's box).
function fillClip() {
  const root = $('clip-sliders');
  const box = app.scene.clip?.box || [app.box.lo, app.box.hi];
  root.replaceChildren();
  for (const [k, axis] of ['x', 'y', 'z'].entries()) {
    for (const [end, word] of [[0, 'min'], [1, 'max']]) {
      const lo = app.box.lo[k];
      const hi = app.box.hi[k];
      const input = Object.assign(document.createElement('input'), {
        type: 'range', id: `clip-${axis}-${word}`, min: String(lo), max: String(hi), step: String((hi - lo) / 100 || 1),
        value: String(box[end][k]), disabled: !$('clip-on').checked });
      input.setAttribute('aria-label', `Clip ${axis} ${word}`);
      const shown = Object.assign(document.createElement('span'), { className: 'muted small', textContent: show(Number(input.value)) });
      input.addEventListener('input', () => (shown.textContent = show(Number(input.value))));
      input.addEventListener('change', sendClip);
      const label = Object.assign(document.createElement('label'), { htmlFor: input.id, textContent: `${axis} ${word}` });
      const row = document.createElement('div');
      row.className = 'row';
      row.append(label, input, shown);
      root.append(row);
    }
  }
  $('clip-range').textContent = `box ${app.box.hi.map((x) => show(x)).join(' × ')}`;
}

// Sends the clip box of the sliders (a slider pushed past its partner moves the partner along).
function sendClip() {
  if (!$('clip-on').checked) return change({ clip: { ...(app.scene.clip || {}), box: null } });
  const lo = [];
  const hi = [];
  for (const [k, axis] of ['x', 'y', 'z'].entries()) {
    const a = Number($(`clip-${axis}-min`).value);
    const b = Number($(`clip-${axis}-max`).value);
    lo[k] = Math.min(a, b);
    hi[k] = Math.max(a, b);
  }
  change({ clip: { ...(app.scene.clip || {}), box: [lo, hi] } });
}

export function wire() {
  $('clip-on').addEventListener('change', () => {
    fillClip();
    sendClip();
  });
}

export function sync() {
  $('clip-on').checked = !!app.scene.clip?.box;
  fillClip();
}
