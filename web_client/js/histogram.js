// Histograms as the server sends them, read into one shape, and drawn on a canvas.
// Depends on: nothing (Canvas 2D).

// {counts, lo, hi}: counts of equal-width bins over [lo, hi]. Accepts "counts" or "bins" with
// "lo"/"hi", "min"/"max", "range": [lo, hi] or "edges" (bins+1 numbers).
export function readHistogram(h) {
  if (!h) return null;
  const counts = h.counts || h.bins || [];
  let lo = h.lo ?? h.min ?? (h.range && h.range[0]) ?? (h.edges && h.edges[0]) ?? 0;
  let hi = h.hi ?? h.max ?? (h.range && h.range[1]) ?? (h.edges && h.edges[h.edges.length - 1]) ?? counts.length;
  if (!(hi > lo)) hi = lo + 1;
  return { counts: counts.map(Number), lo: Number(lo), hi: Number(hi) };
}

// Prepares a canvas for drawing at device resolution; returns its context and CSS size.
export function fitCanvas(canvas) {
  const dpr = Math.min(window.devicePixelRatio || 1, 2);
  const w = canvas.clientWidth || canvas.width;
  const h = canvas.clientHeight || canvas.height;
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w, h };
}

// Draws the histogram's bars: x(value) gives the CSS x of a value, the bars fill [top, bottom].
export function drawBars(ctx, hist, x, top, bottom, log, color) {
  if (!hist || !hist.counts.length) return;
  const f = log ? (c) => Math.log1p(c) : (c) => c;
  const max = Math.max(...hist.counts.map(f)) || 1;
  const w = (hist.hi - hist.lo) / hist.counts.length;
  ctx.fillStyle = color;
  hist.counts.forEach((c, i) => {
    const x0 = x(hist.lo + i * w);
    const x1 = x(hist.lo + (i + 1) * w);
    const hgt = ((bottom - top) * f(c)) / max;
    ctx.fillRect(x0, bottom - hgt, Math.max(1, x1 - x0), hgt);
  });
}
