// The transfer-function editor: the opacity curve of the colour map over the volume's histogram,
// with draggable control points and a colour per point. Depends on: colormaps.js, histogram.js.
import { mapAt } from './colormaps.js';
import { drawBars, fitCanvas } from './histogram.js';

const PAD = { left: 6, right: 6, top: 6, bottom: 16 }; // bottom: the colour strip
const HIT = 7;                                          // CSS px within which a point is grabbed

export class TransferEditor {
  // onChange(colormap, {motion}) runs on every edit; onSelect(point | null) when the selection moves.
  constructor(canvas, { onChange, onSelect }) {
    this.canvas = canvas;
    this.onChange = onChange;
    this.onSelect = onSelect;
    this.points = [[0, 0, 0, 0, 0], [255, 1, 1, 1, 0.2]];
    this.hist = null;
    this.log = true;
    this.selected = -1;
    this.drag = false;
    this.listen();
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  // The value range shown: the histogram's, widened to hold every control point.
  domain() {
    const vs = this.points.map((p) => p[0]);
    let lo = Math.min(...vs, this.hist ? this.hist.lo : Infinity);
    let hi = Math.max(...vs, this.hist ? this.hist.hi : -Infinity);
    if (!(hi > lo)) hi = lo + 1;
    return [lo, hi];
  }

  geometry() {
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    const [lo, hi] = this.domain();
    const iw = w - PAD.left - PAD.right;
    const ih = h - PAD.top - PAD.bottom;
    return {
      w, h, lo, hi,
      x: (v) => PAD.left + ((v - lo) / (hi - lo)) * iw,
      y: (a) => PAD.top + (1 - a) * ih,
      value: (px) => lo + ((px - PAD.left) / iw) * (hi - lo),
      alpha: (py) => Math.min(1, Math.max(0, 1 - (py - PAD.top) / ih)),
    };
  }

  // Replaces the colour map shown (from the scene or a link), keeping the selection if it exists.
  setColormap(points) {
    this.points = points.map((p) => p.slice());
    // The selected point's fields show the new map's point (or nothing).
    this.select(this.selected < this.points.length ? this.selected : -1);
  }

  setHistogram(hist) {
    this.hist = hist;
    this.draw();
  }

  setLog(log) {
    this.log = log;
    this.draw();
  }

  select(i) {
    this.selected = i;
    this.onSelect(i >= 0 ? this.points[i] : null);
    this.draw();
  }

  // The values the selected point may take: between its neighbours' (a typed value outside is
  // refused by the page rather than moved there).
  neighbours() {
    const i = this.selected;
    return [i > 0 ? this.points[i - 1][0] : -Infinity, i < this.points.length - 1 ? this.points[i + 1][0] : Infinity];
  }

  // Changes the selected point (value, colour or opacity), keeping the points in value order
  // (a drag past a neighbour stops at it).
  editSelected(update, { motion = false } = {}) {
    const i = this.selected;
    if (i < 0) return;
    const p = this.points[i].slice();
    Object.assign(p, update);
    const lo = i > 0 ? this.points[i - 1][0] : -Infinity;
    const hi = i < this.points.length - 1 ? this.points[i + 1][0] : Infinity;
    p[0] = Math.min(hi, Math.max(lo, p[0]));
    p[4] = Math.min(1, Math.max(0, p[4]));
    this.points[i] = p;
    this.emit(motion);
    this.onSelect(p);
  }

  removeSelected() {
    if (this.selected < 0 || this.points.length <= 2) return;
    this.points.splice(this.selected, 1);
    this.select(-1);
    this.emit(false);
  }

  emit(motion) {
    this.draw();
    this.onChange(this.points.map((p) => p.map((x) => +x.toPrecision(6))), { motion });
  }

  hit(px, py) {
    const g = this.geometry();
    let best = -1;
    let bestD = HIT;
    this.points.forEach((p, i) => {
      const d = Math.hypot(g.x(p[0]) - px, g.y(p[4]) - py);
      if (d <= bestD) {
        best = i;
        bestD = d;
      }
    });
    return best;
  }

  listen() {
    const c = this.canvas;
    const local = (e) => {
      const r = c.getBoundingClientRect();
      return [e.clientX - r.left, e.clientY - r.top];
    };
    c.addEventListener('contextmenu', (e) => {
      e.preventDefault();
      const i = this.hit(...local(e));
      if (i >= 0) {
        this.selected = i;
        this.removeSelected();
      }
    });
    c.addEventListener('dblclick', (e) => {
      const i = this.hit(...local(e));
      if (i >= 0) {
        this.selected = i;
        this.removeSelected();
      }
    });
    c.addEventListener('pointerdown', (e) => {
      if (e.button !== 0) return;
      const [px, py] = local(e);
      let i = this.hit(px, py);
      if (i < 0) {
        // A click on empty space adds a point on the curve's colour at that value.
        const g = this.geometry();
        const v = g.value(px);
        const rgba = mapAt(this.points, v);
        i = this.points.findIndex((p) => p[0] > v);
        if (i < 0) i = this.points.length;
        this.points.splice(i, 0, [v, rgba[0], rgba[1], rgba[2], g.alpha(py)]);
        this.emit(false);
      }
      this.select(i);
      this.drag = true;
      c.setPointerCapture(e.pointerId);
    });
    c.addEventListener('pointermove', (e) => {
      if (!this.drag) return;
      const g = this.geometry();
      const [px, py] = local(e);
      this.editSelected({ 0: g.value(px), 4: g.alpha(py) }, { motion: true });
    });
    const end = () => {
      if (!this.drag) return;
      this.drag = false;
      this.emit(false);
    };
    c.addEventListener('pointerup', end);
    c.addEventListener('pointercancel', end);
    c.addEventListener('keydown', (e) => this.key(e));
  }

  key(e) {
    const n = this.points.length;
    const [lo, hi] = this.domain();
    const stepV = (hi - lo) / 100;
    const p = this.points[this.selected];
    const moves = {
      ArrowLeft: () => p && this.editSelected({ 0: p[0] - stepV }),
      ArrowRight: () => p && this.editSelected({ 0: p[0] + stepV }),
      ArrowUp: () => p && this.editSelected({ 4: p[4] + 0.01 }),
      ArrowDown: () => p && this.editSelected({ 4: p[4] - 0.01 }),
      PageUp: () => this.select((this.selected + 1) % n),
      PageDown: () => this.select((this.selected - 1 + n) % n),
      Delete: () => this.removeSelected(),
      Backspace: () => this.removeSelected(),
    };
    if (!moves[e.key]) return;
    e.preventDefault();
    moves[e.key]();
  }

  draw() {
    const { ctx, w, h } = fitCanvas(this.canvas);
    const g = this.geometry();
    ctx.clearRect(0, 0, w, h);
    drawBars(ctx, this.hist, g.x, PAD.top, h - PAD.bottom, this.log, 'rgba(120, 140, 165, 0.45)');
    // The colour strip: what each value maps to, at full brightness.
    for (let px = PAD.left; px < w - PAD.right; px++) {
      const [r, gg, b] = mapAt(this.points, g.value(px));
      ctx.fillStyle = `rgb(${r * 255},${gg * 255},${b * 255})`;
      ctx.fillRect(px, h - PAD.bottom + 4, 1, PAD.bottom - 6);
    }
    // The opacity curve, extended flat to the edges (the map is clamped outside its points).
    const pts = this.points.map((p) => [g.x(p[0]), g.y(p[4])]);
    ctx.beginPath();
    ctx.moveTo(PAD.left, pts[0][1]);
    for (const [x, y] of pts) ctx.lineTo(x, y);
    ctx.lineTo(w - PAD.right, pts[pts.length - 1][1]);
    ctx.strokeStyle = '#e8edf3';
    ctx.lineWidth = 1.5;
    ctx.stroke();
    this.points.forEach((p, i) => {
      ctx.beginPath();
      ctx.arc(pts[i][0], pts[i][1], i === this.selected ? 6 : 4.5, 0, 2 * Math.PI);
      ctx.fillStyle = `rgb(${p[1] * 255},${p[2] * 255},${p[3] * 255})`;
      ctx.fill();
      ctx.strokeStyle = i === this.selected ? '#4fa3ff' : '#e8edf3';
      ctx.lineWidth = i === this.selected ? 2 : 1;
      ctx.stroke();
    });
  }
}
