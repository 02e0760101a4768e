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

// The values a channel's contrast window may take: its samples' range as stored (`allowed`:
// {min, max, bits} from the volume's type; null for float data or a channel with its own chain,
// whose output range the page does not know), low below high. `changed` ('lo' or 'hi') is the
// field just edited: an order conflict is blamed on it, since the other one was accepted before.
// Returns {lo, hi} or {error, which} (which: the field to mark).
export function checkWindow(loText, hiText, { changed = 'hi', allowed = null, badLo = false, badHi = false } = {}) {
  const own = allowed ? { min: allowed.min, max: allowed.max } : {};
  const of = allowed?.bits ? ` This channel holds ${allowed.bits}-bit values.` : '';
  const spec = { lo: { label: 'Contrast low', ...own }, hi: { label: 'Contrast high', ...own } };
  const text = { lo: loText, hi: hiText };
  const bad = { lo: badLo, hi: badHi };
  const value = {};
  // Each field against its own range first, the edited one before the other.
  for (const which of changed === 'lo' ? ['lo', 'hi'] : ['hi', 'lo']) {
    const r = checkNumber(text[which], spec[which], bad[which]);
    if (r.error) return { error: r.error + of, which };
    value[which] = r.value;
  }
  if (value.lo < value.hi) return { lo: value.lo, hi: value.hi };
  const error = changed === 'lo'
    ? `Contrast low must be less than contrast high, ${show(value.hi)} (not ${show(value.lo)}).`
    : `Contrast high must be more than contrast low, ${show(value.lo)} (not ${show(value.hi)}).`;
  return { error, which: changed };
}

export class ChannelsPanel {
  // list: the element that holds the rows; onChange(channels, field) runs after every edit that
  // passes its checks; onError(field, message) when one does not (nothing is sent then);
  // allowed(channel entry) gives checkWindow's `allowed` for it.
  constructor(list, { onChange, onError, onClear, allowed = () => null }) {
    this.list = list;
    this.onChange = onChange;
    this.onError = onError;
    this.onClear = onClear;
    this.allowed = allowed;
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
    const inputs = { lo, hi };
    const contrast = (changed) => {
      const field = `channels[${i}].colormap`;
      const r = checkWindow(lo.value, hi.value, {
        changed, allowed: this.allowed(this.channels[i]), badLo: lo.validity.badInput, badHi: hi.validity.badInput });
      for (const [k, input] of Object.entries(inputs)) {
        if (r.error && r.which === k) input.setAttribute('aria-invalid', 'true');
        else input.removeAttribute('aria-invalid');
      }
      if (r.error) return this.onError(field, r.error);
      this.onClear(field);
      this.edit(i, { lo: r.lo, hi: r.hi });
    };
    lo.addEventListener('change', () => contrast('lo'));
    hi.addEventListener('change', () => contrast('hi'));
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
