// The filter-chain editor: the operators of CONTRACT.md "Operators of a chain" with a control per
// parameter (slider plus number field); add, remove, reorder, disable. What is typed is checked
// against the server's rules (docs/filters.md) before it is sent. Depends on: the DOM,
// errors.js, validate.js.
import { clearField, showMessage } from './errors.js';
import { checkNumber } from './validate.js';

// Parameter kinds: num (slider+number), int, odd (odd window width), vec3 (sigma per axis),
// choice, pairs (intensity table points), list (convolution mask). min/max are the slider's
// range; `data: true` ranges are values in the data range [lo, hi], `data: 'span'` ones are
// differences, fractions of hi - lo. `limits` are the server's rules ({min, max, minOpen}).
const UNITS = { kind: 'choice', options: ['voxels', 'physical'], value: 'voxels' };
const SIGMA = { min: 0, max: 32 };
const POSITIVE = { min: 0, minOpen: true };
export const OPERATORS = {
  gaussian: { label: 'Gaussian', params: {
    sigma: { kind: 'vec3', min: 0, max: 8, step: 0.1, value: [1, 1, 1], limits: SIGMA },
    units: UNITS } },
  median: { label: 'median', params: { size: { kind: 'odd', min: 3, max: 7, value: 3, limits: { min: 3, max: 7 } } } },
  mean: { label: 'box mean', params: { size: { kind: 'odd', min: 3, max: 15, value: 3, limits: { min: 1, max: 15 } } } },
  unsharp: { label: 'unsharp mask', params: {
    gamma: { kind: 'num', min: 0, max: 5, step: 0.05, value: 1, limits: { min: 0, max: 100 } },
    sigma: { kind: 'num', min: 0.1, max: 8, step: 0.1, value: 1, limits: { min: 0, max: 32, minOpen: true } },
    units: UNITS } },
  sharpen: { label: 'sharpen (Laplacian masking)', params: {} },
  laplacian: { label: 'Laplacian', params: {} },
  gradient_magnitude: { label: 'gradient magnitude', params: {} },
  gradient_threshold: { label: 'gradient threshold', params: {
    threshold: { kind: 'num', min: 0, max: 1, step: 0.001, value: 0.1, data: 'span', limits: { min: 0 } } } },
  dilate: { label: 'dilate (max)', params: { size: { kind: 'odd', min: 3, max: 9, value: 3, limits: { min: 1, max: 15 } } } },
  erode: { label: 'erode (min)', params: { size: { kind: 'odd', min: 3, max: 9, value: 3, limits: { min: 1, max: 15 } } } },
  diffusion: { label: 'anisotropic diffusion', params: {
    kappa: { kind: 'num', min: 0.001, max: 1, step: 0.001, value: 0.1, data: 'span', limits: POSITIVE },
    iterations: { kind: 'int', min: 1, max: 50, value: 5, limits: { min: 1, max: 200 } },
    step: { kind: 'num', min: 0.01, max: 0.16, step: 0.01, value: 0.1, limits: { min: 0, max: 1 / 6, minOpen: true } } } },
  // Centre and width over the whole data range: the output is the input scaled to [0, 1], and
  // the colour map is rescaled with it (panels/transfer.js), so the picture stays as it was.
  window: { label: 'window / level', params: {
    center: { kind: 'num', min: 0, max: 1, step: 0.001, value: 0.5, data: true, limits: {} },
    width: { kind: 'num', min: 0.001, max: 1, step: 0.001, value: 1, data: 'span', limits: POSITIVE } } },
  gamma: { label: 'gamma', params: { gamma: { kind: 'num', min: 0.1, max: 5, step: 0.05, value: 1, limits: { min: 0, max: 100, minOpen: true } } } },
  equalize: { label: 'histogram equalisation', params: { bins: { kind: 'int', min: 16, max: 4096, value: 256, limits: { min: 2, max: 65536 } } } },
  intensity_table: { label: 'intensity table', params: {
    points: { kind: 'pairs', value: [[0, 0], [1, 1]], data: true } } },
  convolve: { label: 'convolution', params: {
    size: { kind: 'odd', min: 3, max: 7, value: 3, limits: { min: 1, max: 15 } },
    mask: { kind: 'list', value: boxMask(3) } } },
  bleach_correction: { label: 'bleach correction', params: {} },
};

// The m³ box-mean mask (what a convolution's mask becomes when its size changes).
function boxMask(m) {
  return Array(m * m * m).fill(+(1 / (m * m * m)).toPrecision(6));
}

// A new stage of `op` with default parameters; `range` = [lo, hi] of the data scales the
// defaults of data-unit parameters.
export function newStage(op, range) {
  const [lo, hi] = range;
  const stage = { op, enabled: true };
  for (const [name, p] of Object.entries(OPERATORS[op].params)) {
    let v = structuredClone(p.value);
    if (p.data && p.kind === 'num') v = +((p.data === 'span' ? 0 : lo) + v * (hi - lo)).toPrecision(4);
    if (p.data && p.kind === 'pairs') v = v.map(([a, b]) => [lo + a * (hi - lo), lo + b * (hi - lo)]);
    stage[name] = v;
  }
  return stage;
}

let uid = 0;
const el = (tag, props = {}, ...children) => {
  const e = Object.assign(document.createElement(tag), props);
  e.append(...children);
  return e;
};

// A slider and a number field bound together; `commit(value)` runs when either is settled with
// a value that passes `check` (checkNumber's spec); otherwise the row says why.
function sliderRow(label, field, value, { min, max, step }, check, commit) {
  const id = `p${++uid}`;
  const slider = el('input', { type: 'range', min: Math.min(min, value), max: Math.max(max, value), step, value, id });
  const num = el('input', { type: 'number', step, value });
  num.setAttribute('aria-label', label);
  // The slider follows the number only once it passes: letters read as '' would put it in the
  // middle of its range.
  const settle = (text, bad) => {
    const r = checkNumber(text, { label, ...check }, bad);
    if (r.error) return showMessage(field, r.error, '', { local: true });
    clearField(field);
    slider.value = String(r.value);
    commit(r.value);
  };
  slider.addEventListener('input', () => (num.value = slider.value));
  slider.addEventListener('change', () => settle(slider.value, false));
  num.addEventListener('change', () => settle(num.value, num.validity.badInput));
  const row = el('div', { className: 'row' }, el('label', { htmlFor: id, textContent: label }), slider, num);
  row.dataset.field = field;
  return row;
}

// A text field for lists of numbers; `parse(text)` returns the value or throws a readable Error.
function textRow(label, field, text, parse, commit) {
  const id = `p${++uid}`;
  const input = el('input', { type: 'text', id, value: text, spellcheck: false });
  const row = el('div', { className: 'row' }, el('label', { htmlFor: id, textContent: label }), input);
  row.dataset.field = field;
  input.addEventListener('change', () => {
    let value;
    try {
      value = parse(input.value);
    } catch (err) {
      showMessage(field, err.message, '', { local: true });
      return;
    }
    clearField(field);
    commit(value);
  });
  return row;
}

const numbers = (text) => {
  const xs = text.split(/[\s,;]+/).filter(Boolean).map(Number);
  if (!xs.length || xs.some((x) => !Number.isFinite(x))) throw new Error('Give numbers separated by commas.');
  return xs;
};

export class ChainEditor {
  // onChange(chain) after every edit; range() = [lo, hi] of the current data.
  constructor(list, { onChange, range }) {
    this.list = list;
    this.onChange = onChange;
    this.range = range;
    this.chain = [];
    this.times = [];
  }

  setChain(chain) {
    this.chain = structuredClone(chain);
    this.render();
  }

  // Shows each stage's compute time in ms (as the server reports it; shorter arrays are fine).
  setTimes(times) {
    this.times = times || [];
    this.list.querySelectorAll('.stage').forEach((li, i) => {
      const t = this.times[i];
      li.querySelector('.ms').textContent = Number.isFinite(t) ? `${t.toFixed(t < 10 ? 1 : 0)} ms` : '';
    });
  }

  add(op) {
    this.chain.push(newStage(op, this.range()));
    this.commit();
  }

  commit() {
    this.render();
    this.onChange(structuredClone(this.chain));
  }

  render() {
    this.list.replaceChildren(...this.chain.map((s, i) => this.stageItem(s, i)));
    this.setTimes(this.times);
  }

  stageItem(stage, i) {
    const spec = OPERATORS[stage.op] || { label: stage.op, params: {} };
    const field = `transfer.chain[${i}]`;
    const button = (text, label, action, disabled = false) => {
      const b = el('button', { type: 'button', className: 'icon', textContent: text, title: label, disabled });
      b.setAttribute('aria-label', `${label} ${spec.label}`);
      b.addEventListener('click', action);
      return b;
    };
    const enabled = el('input', { type: 'checkbox', checked: stage.enabled !== false });
    enabled.setAttribute('aria-label', `Enable ${spec.label}`);
    enabled.addEventListener('change', () => {
      stage.enabled = enabled.checked;
      this.commit();
    });
    const move = (d) => () => {
      [this.chain[i], this.chain[i + d]] = [this.chain[i + d], this.chain[i]];
      this.commit();
    };
    const head = el('div', { className: 'stage-head' },
      enabled, el('span', { className: 'name', textContent: `${i + 1}. ${spec.label}` }), el('span', { className: 'ms' }),
      button('↑', 'Move up', move(-1), i === 0),
      button('↓', 'Move down', move(1), i === this.chain.length - 1),
      button('✕', 'Remove', () => {
        this.chain.splice(i, 1);
        this.commit();
      }));
    const li = el('li', { className: 'stage' + (stage.enabled === false ? ' disabled' : '') }, head);
    li.dataset.field = field;
    li.dataset.op = stage.op;
    for (const [name, p] of Object.entries(spec.params)) li.append(this.paramRow(stage, name, p, `${field}.${name}`));
    return li;
  }

  paramRow(stage, name, p, field) {
    const set = (v) => {
      stage[name] = v;
      this.commit();
    };
    const v = stage[name] ?? p.value;
    const [lo, hi] = this.range();
    // Messages name the stage as well as the parameter ("Median size must be odd ...").
    const op = (OPERATORS[stage.op] || { label: stage.op }).label;
    const label = `${op[0].toUpperCase()}${op.slice(1)} ${name}`;
    const check = { ...p.limits, integer: p.kind === 'int', odd: p.kind === 'odd', label };
    if (p.kind === 'num' || p.kind === 'int' || p.kind === 'odd') {
      const base = p.data === 'span' ? 0 : lo;
      const scaled = p.data ? { min: base + p.min * (hi - lo), max: base + p.max * (hi - lo), step: 'any' } : p;
      const step = p.kind === 'odd' ? 2 : p.kind === 'int' ? 1 : scaled.step;
      return sliderRow(name, field, v, { min: scaled.min, max: scaled.max, step }, check, (x) => {
        // A convolution mask has size³ numbers: a new size starts from the box mean.
        if (stage.op === 'convolve' && name === 'size') stage.mask = boxMask(x);
        set(x);
      });
    }
    if (p.kind === 'vec3') {
      // One slider sets all three axes (the common case); the text field edits them apart.
      const row = sliderRow(name, `${field}[0]`, v[0], p, { ...check, minOpen: true }, (x) => set([x, x, x]));
      const axes = textRow(`${name} x,y,z`, field, v.join(', '), (t) => {
        const xs = numbers(t);
        if (xs.length !== 3) throw new Error(`${name} needs three numbers: x, y, z`);
        for (const x of xs) {
          const r = checkNumber(x, { label: name, ...check });
          if (r.error) throw new Error(r.error);
        }
        if (xs.every((x) => x === 0)) throw new Error(`${name} must not be 0 on all three axes`);
        return xs;
      }, set);
      return el('div', {}, row, axes);
    }
    if (p.kind === 'choice') {
      const id = `p${++uid}`;
      const select = el('select', { id }, ...p.options.map((o) => el('option', { value: o, textContent: o })));
      select.value = v;
      select.addEventListener('change', () => set(select.value));
      const row = el('div', { className: 'row' }, el('label', { htmlFor: id, textContent: name }), select);
      row.dataset.field = field;
      return row;
    }
    if (p.kind === 'pairs') {
      return textRow('in:out, …', field, v.map(([a, b]) => `${a}:${b}`).join(', '), (t) =>
        t.split(',').map((pair) => {
          const xy = pair.split(':').map(Number);
          if (xy.length !== 2 || xy.some((x) => !Number.isFinite(x))) throw new Error('Give pairs in:out separated by commas, e.g. 0:0, 255:1.');
          return xy;
        }), set);
    }
    return textRow(name, field, v.join(', '), numbers, set);
  }
}
