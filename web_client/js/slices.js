// The three orthogonal slice views (XY, XZ, YZ) of the session's /slice endpoint with a shared
// voxel cursor: a click in one moves the other two's planes. Depends on: the browser's DOM.

// Per view: the plane's axis, and which cursor axes run to the right and up (docs/api.md "Slice
// views": z has x right and +y up, y has x right and +z up, x has z right and +y up).
const VIEWS = [
  { axis: 'z', name: 'XY', right: 0, up: 1, normal: 2 },
  { axis: 'y', name: 'XZ', right: 0, up: 2, normal: 1 },
  { axis: 'x', name: 'YZ', right: 2, up: 1, normal: 0 },
];

export class SliceViews {
  // root: the element to fill; fetchSlice(axis, index, width) resolves to an image Blob;
  // onError(err) for a failed fetch.
  constructor(root, { fetchSlice, onError }) {
    this.root = root;
    this.fetchSlice = fetchSlice;
    this.onError = onError;
    this.dims = [1, 1, 1];
    this.cursor = [0, 0, 0];
    this.shown = ['', '', ''];  // per view, what its image shows (scene key and index)
    this.pending = Promise.resolve();
    this.views = VIEWS.map((v) => this.figure(v));
  }

  figure(v) {
    const fig = document.createElement('figure');
    fig.className = 'slice-view';
    fig.dataset.axis = v.axis;
    const img = Object.assign(document.createElement('img'), { alt: `${v.name} slice`, draggable: false });
    const h = Object.assign(document.createElement('div'), { className: 'cursor-h' });
    const w = Object.assign(document.createElement('div'), { className: 'cursor-v' });
    const cap = document.createElement('figcaption');
    const frame = Object.assign(document.createElement('div'), { className: 'slice-frame' });
    frame.append(img, h, w);
    fig.append(frame, cap);
    frame.addEventListener('click', (e) => {
      const r = img.getBoundingClientRect();
      const u = (e.clientX - r.left) / r.width;
      const t = 1 - (e.clientY - r.top) / r.height;
      const c = this.cursor.slice();
      c[v.right] = clampIndex(Math.floor(u * this.dims[v.right]), this.dims[v.right]);
      c[v.up] = clampIndex(Math.floor(t * this.dims[v.up]), this.dims[v.up]);
      this.setCursor(c);
    });
    this.root.append(fig);
    return { ...v, img, h, w, cap };
  }

  // A new volume: its voxel counts, the cursor at its centre.
  setVolume(dims) {
    if (dims.join() === this.dims.join()) return;
    this.dims = dims.slice();
    this.cursor = dims.map((n) => Math.floor(n / 2));
    this.shown = ['', '', ''];
  }

  // Moves the shared cursor (voxel indices) and refreshes the views whose plane moved.
  setCursor(c) {
    this.cursor = c.map((x, i) => clampIndex(x, this.dims[i]));
    return this.refresh(this.key);
  }

  // Fetches the planes that differ from what is shown for the scene `key` (one after another: the
  // server renders a session's requests in turn anyway).
  refresh(key) {
    this.key = key;
    this.pending = this.pending.then(() => this.update()).catch((err) => this.onError(err));
    return this.pending;
  }

  async update() {
    for (const [k, v] of this.views.entries()) {
      const index = this.cursor[v.normal];
      const want = `${this.key}|${index}`;
      this.drawCursor(v);
      v.cap.textContent = `${v.name} · ${v.axis} = ${index}`;
      if (this.shown[k] === want) continue;
      const width = Math.max(64, Math.round(v.img.parentElement.clientWidth * devicePixelRatio));
      const blob = await this.fetchSlice(v.axis, index, width);
      if (v.img.src) URL.revokeObjectURL(v.img.src);
      v.img.src = URL.createObjectURL(blob);
      await v.img.decode();
      this.shown[k] = want;
    }
  }

  drawCursor(v) {
    v.w.style.left = `${(100 * (this.cursor[v.right] + 0.5)) / this.dims[v.right]}%`;
    v.h.style.top = `${100 - (100 * (this.cursor[v.up] + 0.5)) / this.dims[v.up]}%`;
  }
}

const clampIndex = (i, n) => Math.min(n - 1, Math.max(0, i));
