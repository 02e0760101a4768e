// The Channels panel of a multi-channel volume: one row per scene `channels` entry with its
// visibility, colour and contrast window (CONTRACT "Microscopy scene fields"). Depends on:
// scene.js (colour hex), validate.js (number checks).
import { fromHex, toHex } from './scene.js';
import { checkNumber, show } from './validate.js';

// A channel's colour map as the panel edits it: its colour (the last point's), the window from
// the first to the last point, and the top opacity. Maps of other shapes read the same way.
export function windowOf(colormap) {
  const first = colormap[0];
  const last = colormap[colormap.length - 1];
  return { color: last.slice(1, 4), lo: first[0], hi: last[0], opacity: Math.max(...colormap.map((p) => p[4])) };
}

// The linear ramp in one colour from transparent at `lo` to `opacity` at `hi`.
export function windowMap({ color, lo, hi, opacity }) {
  const [r, g, b] = color;
  return [[lo, r, g, b, 0], [hi, r, g, b, opacity]];
}

// `colormap` moved onto the window `part` (lo, hi) and recoloured (color): its points keep their
// place in the window and their opacities, so the server's default curve (a cube over the window)
// keeps its shape instead of turning into a hazier straight ramp; a two-point map is the ramp.
export function rewindow(colormap, part) {
  const w = { ...windowOf(colormap), ...part };
  const old = windowOf(colormap);
  if (!(old.hi > old.lo)) return windowMap(w);
  const k = (w.hi - w.lo) / (old.hi - old.lo);
  const [r, g, b] = w.color;
  return colormap.map(([v, , , , a]) => [+(w.lo + (v - old.lo) * k).toPrecision(7), r, g, b, a]);
}

export class ChannelsPanel {
  // list: the element that holds the rows; onChange(channels, field) runs after every edit that
  // passes its checks; onError(field, message) when one does not (nothing is sent then).
  constructor(list, { onChange, onError, onClear }) {
    this.list = list;
    this.onChange = onChange;
    this.onError = onError;
    this.onClear = onClear;
    this.channels = [];
  }

  // Shows the rows of `channels` (a copy is kept and edited).
  set(channels) {
    this.channels = structuredClone(channels || []);
    this.list.replaceChildren(...this.channels.map((c, i) => this.row(c, i)));
  }

  row(c, i) {
    const w = windowOf(c.colormap);
    const li = document.createElement('li');
    li.className = 'channel-row';
    li.dataset.channel = String(c.channel ?? i);
    li.dataset.field = `channels[${i}]`;
    const visible = Object.assign(document.createElement('input'), { type: 'checkbox', checked: c.visible !== false, title: 'Show this channel' });
    const color = Object.assign(document.createElement('input'), { type: 'color', value: toHex(w.color), title: 'Colour of this channel' });
    const num = (value, label) => Object.assign(document.createElement('input'), {
      type: 'number', step: 'any', value: String(+Number(value).toPrecision(6)), title: label, ariaLabel: `Channel ${c.channel ?? i} ${label}` });
    const lo = num(w.lo, 'contrast low');
    const hi = num(w.hi, 'contrast high');
    lo.className = 'ch-lo';
    hi.className = 'ch-hi';
    const name = Object.assign(document.createElement('span'), { textContent: `ch ${c.channel ?? i}` });
    visible.addEventListener('change', () => {
      this.channels[i].visible = visible.checked;
      this.onChange(this.channels, `channels[${i}].visible`);
    });
    color.addEventListener('input', () => this.edit(i, { color: fromHex(color.value) }));
    const contrast = () => {
      const field = `channels[${i}].colormap`;
      const a = checkNumber(lo.value, { label: 'Contrast low' }, lo.validity.badInput);
      const b = a.error ? a : checkNumber(hi.value, { label: 'Contrast high', min: a.value, minOpen: true }, hi.validity.badInput);
      if (a.error || b.error) return this.onError(field, (a.error || b.error));
      this.onClear(field);
      this.edit(i, { lo: a.value, hi: b.value });
    };
    lo.addEventListener('change', contrast);
    hi.addEventListener('change', contrast);
    li.append(visible, color, name, lo, Object.assign(document.createElement('span'), { textContent: '…' }), hi);
    li.title = `window ${show(w.lo)} … ${show(w.hi)}, opacity up to ${show(w.opacity)}`;
    return li;
  }

  // Moves channel i's window or colour (the rest kept) and sends the channels.
  edit(i, part) {
    const c = this.channels[i];
    c.colormap = rewindow(c.colormap, part);
    this.onChange(this.channels, `channels[${i}].colormap`);
  }
}
