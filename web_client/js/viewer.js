// The view: shows frames, turns pointer, wheel and keys into camera changes, reports its size
// in device pixels, and keeps the overlay (fps, latency, slices, scale). Depends on: camera.js.
import * as cam from './camera.js';

const MAX_DPR = 2;        // beyond 2 device pixels per CSS pixel the extra detail is not visible
const MAX_SIZE = 4096;    // the contract's largest image side
const NUDGE = (5 * Math.PI) / 180;

export class Viewer {
  // hooks: camera() -> explicit camera; box() -> volume box; setCamera(c, {motion});
  // reset(); resize(width, height) in device pixels.
  constructor(el, hooks) {
    this.el = el;
    this.img = el.querySelector('#frame');
    this.hooks = hooks;
    this.drag = null;
    this.shownAt = [];
    this.url = '';
    this.stats = { motionFrames: 0, stillFrames: 0, refiningFrames: 0 };
    this.listen();
    this.observeSize();
  }

  // Shows a frame and updates the overlay.
  show(f, motion) {
    const url = URL.createObjectURL(f.blob);
    const old = this.url;
    this.img.onload = () => old && URL.revokeObjectURL(old);
    this.img.src = url;
    this.url = url;
    // A progressive still's fast frame (the refined still follows) counts as a motion frame.
    const kind = f.refining ? 'refining' : motion ? 'motion' : 'still';
    this.img.dataset.kind = kind;
    if (motion) this.stats.motionFrames++;
    else this.stats.stillFrames++;
    if (f.refining) this.stats.refiningFrames++;
    const now = performance.now();
    this.shownAt.push(now);
    while (this.shownAt.length && now - this.shownAt[0] > 1000) this.shownAt.shift();
    const set = (id, v) => (document.getElementById(id).textContent = v);
    const fmt = (x, unit = '') => (Number.isFinite(x) ? `${Math.round(x)}${unit}` : '–');
    set('ov-fps', String(this.shownAt.length));
    set('ov-latency', fmt(f.latencyMs, ' ms'));
    set('ov-render', fmt(f.renderMs, ' ms'));
    set('ov-slices', fmt(f.slices));
    set('ov-db', fmt(f.estimatedDb, ' dB'));
    set('ov-scale', Number.isFinite(f.scale) ? f.scale.toFixed(2) : '–');
    // A pyramid's level: motion draws the one held, a still the finer one its view needs.
    document.getElementById('ov-level-box').hidden = !Number.isFinite(f.level);
    set('ov-level', fmt(f.level));
    // Which method drew it: what `auto` chose.
    set('ov-kind', `${kind === 'refining' ? 'refining…' : kind}${f.method ? ' · ' + f.method : ''}`);
  }

  // Normalised view coordinates of a pointer event: the shorter side spans -1..1, y up.
  point(e) {
    const r = this.el.getBoundingClientRect();
    const s = Math.min(r.width, r.height) / 2;
    return [(e.clientX - r.left - r.width / 2) / s, (r.top + r.height / 2 - e.clientY) / s];
  }

  listen() {
    const el = this.el;
    el.addEventListener('contextmenu', (e) => e.preventDefault());
    el.addEventListener('pointerdown', (e) => {
      // The view's own buttons and help card are not part of the picture.
      if ((e.button !== 0 && e.button !== 2) || e.target.closest('button, .help')) return;
      el.setPointerCapture(e.pointerId);
      el.focus();
      this.drag = { pan: e.button === 2 || e.shiftKey, last: this.point(e) };
      el.classList.add('dragging');
    });
    el.addEventListener('pointermove', (e) => {
      if (!this.drag) return;
      const p = this.point(e);
      const q = this.drag.last;
      this.drag.last = p;
      const c = this.hooks.camera();
      // Pan works in half-view-height units: the normalised coordinates use the shorter side.
      const r = el.getBoundingClientRect();
      const k = Math.min(r.width, r.height) / r.height;
      const next = this.drag.pan ? cam.pan(c, (p[0] - q[0]) * k, (p[1] - q[1]) * k) : cam.arcball(c, q, p);
      this.hooks.setCamera(next, { motion: true });
    });
    const end = (e) => {
      if (!this.drag) return;
      this.drag = null;
      el.classList.remove('dragging');
      if (el.hasPointerCapture(e.pointerId)) el.releasePointerCapture(e.pointerId);
    };
    el.addEventListener('pointerup', end);
    el.addEventListener('pointercancel', end);
    el.addEventListener('wheel', (e) => {
      e.preventDefault();
      const px = e.deltaMode === 1 ? e.deltaY * 16 : e.deltaY;
      this.hooks.setCamera(cam.zoom(this.hooks.camera(), Math.exp(-px * 0.0015), this.hooks.box()), { motion: true });
    }, { passive: false });
    el.addEventListener('dblclick', () => this.hooks.reset());
    el.addEventListener('keydown', (e) => this.key(e));
  }

  key(e) {
    const c = this.hooks.camera();
    const f = cam.frame(c);
    const arrows = { ArrowLeft: [-1, 0], ArrowRight: [1, 0], ArrowUp: [0, 1], ArrowDown: [0, -1] };
    let next = null;
    if (arrows[e.key]) {
      const [x, y] = arrows[e.key];
      if (e.shiftKey) next = cam.pan(c, 0.05 * x, 0.05 * y);
      else next = x ? cam.turn(c, f.up, -x * NUDGE) : cam.turn(c, f.right, y * NUDGE);
    } else if (e.key === '+' || e.key === '=') {
      next = cam.zoom(c, 1.1, this.hooks.box());
    } else if (e.key === '-') {
      next = cam.zoom(c, 1 / 1.1, this.hooks.box());
    } else if (e.key === 'Home' || e.key === 'r') {
      e.preventDefault();
      this.hooks.reset();
      return;
    } else {
      return;
    }
    e.preventDefault();
    // A key press is a single step: it gets a motion frame now and a still one when keys rest.
    this.hooks.setCamera(next, { motion: true });
  }

  // The view's size in device pixels (ratio capped at MAX_DPR, sides at MAX_SIZE, aspect kept).
  size() {
    const r = this.el.getBoundingClientRect();
    const dpr = Math.min(window.devicePixelRatio || 1, MAX_DPR);
    let w = r.width * dpr;
    let h = r.height * dpr;
    const over = Math.max(w, h) / MAX_SIZE;
    if (over > 1) {
      w /= over;
      h /= over;
    }
    return [Math.max(16, Math.round(w)), Math.max(16, Math.round(h))];
  }

  observeSize() {
    let timer = 0;
    let last = '';
    new ResizeObserver(() => {
      clearTimeout(timer);
      timer = setTimeout(() => {
        const [w, h] = this.size();
        if (`${w}x${h}` === last) return;
        last = `${w}x${h}`;
        this.hooks.resize(w, h);
      }, 100);
    }).observe(this.el);
  }
}
