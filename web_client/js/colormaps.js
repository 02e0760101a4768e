// Colour presets and the contract's colour map evaluation (piecewise linear in value, clamped),
// plus histogram percentiles for auto-contrast. Depends on: nothing.

// Each preset: colour stops [t, r, g, b] over t in 0..1.
export const PRESETS = {
  grey: [[0, 0, 0, 0], [1, 1, 1, 1]],
  fire: [[0, 0, 0, 0], [0.35, 0.75, 0.05, 0], [0.7, 1, 0.6, 0], [1, 1, 1, 0.85]],
  ice: [[0, 0, 0, 0.1], [0.4, 0, 0.4, 0.9], [0.75, 0.3, 0.85, 1], [1, 0.9, 1, 1]],
  green: [[0, 0, 0, 0], [1, 0, 1, 0]],
  magenta: [[0, 0, 0, 0], [1, 1, 0, 1]],
  cyan: [[0, 0, 0, 0], [1, 0, 1, 1]],
  red: [[0, 0, 0, 0], [1, 1, 0, 0]],
  yellow: [[0, 0, 0, 0], [1, 1, 1, 0]],
  blue: [[0, 0, 0, 0], [1, 0.2, 0.4, 1]],
  viridis: [[0, 0.267, 0.005, 0.329], [0.25, 0.229, 0.322, 0.546], [0.5, 0.128, 0.567, 0.551],
    [0.75, 0.369, 0.789, 0.383], [1, 0.993, 0.906, 0.144]],
};

// Linear interpolation through sorted rows [key, ...values] at `x`, clamped outside.
function through(rows, x) {
  if (x <= rows[0][0]) return rows[0].slice(1);
  for (let i = 1; i < rows.length; i++) {
    if (x <= rows[i][0]) {
      const a = rows[i - 1];
      const b = rows[i];
      const t = b[0] > a[0] ? (x - a[0]) / (b[0] - a[0]) : 1;
      return a.slice(1).map((v, k) => v + (b[k + 1] - v) * t);
    }
  }
  return rows[rows.length - 1].slice(1);
}

// The preset's colour [r, g, b] at t in 0..1.
export const presetColor = (name, t) => through(PRESETS[name], t);

// The colour map's [r, g, b, a] at a data value (CONTRACT.md: piecewise linear, clamped).
export const mapAt = (colormap, v) => through(colormap, v);

// The colour map recoloured by a preset between its first and last value, keeping its opacity
// curve: points are added at the preset's stops so that its colours survive interpolation.
export function recolor(colormap, name) {
  const lo = colormap[0][0];
  const hi = colormap[colormap.length - 1][0];
  const values = new Set(colormap.map((p) => p[0]));
  if (hi > lo) for (const [t] of PRESETS[name]) values.add(lo + t * (hi - lo));
  return [...values].sort((a, b) => a - b).map((v) => {
    const t = hi > lo ? (v - lo) / (hi - lo) : 1;
    return [v, ...presetColor(name, t).map(round4), mapAt(colormap, v)[3]];
  });
}

// A ramp from `lo` to `hi`: opacity from 0 to `alpha`, colours from the preset.
export function ramp(name, lo, hi, alpha) {
  const stops = PRESETS[name].map(([t]) => t);
  return stops.map((t) => [+(lo + t * (hi - lo)).toPrecision(6), ...presetColor(name, t).map(round4), round4(alpha * t)]);
}

const round4 = (x) => +x.toFixed(4);

// The preset whose colours the map shows (each point within 0.01 of the preset at its place
// between the first and last value), or 'custom': what the Preset box says after a link.
export function presetOf(colormap) {
  const lo = colormap[0][0];
  const hi = colormap[colormap.length - 1][0];
  const fits = (name) => colormap.every((p) => {
    const t = hi > lo ? (p[0] - lo) / (hi - lo) : 1;
    return presetColor(name, t).every((c, k) => Math.abs(c - p[k + 1]) <= 0.01);
  });
  return Object.keys(PRESETS).find(fits) || 'custom';
}

// The data value below which a fraction p of the histogram's samples lie.
export function percentile(hist, p) {
  const total = hist.counts.reduce((a, b) => a + b, 0);
  if (!total) return hist.lo;
  const w = (hist.hi - hist.lo) / hist.counts.length;
  let acc = 0;
  for (let i = 0; i < hist.counts.length; i++) {
    const next = acc + hist.counts[i];
    if (next >= p * total) {
      const frac = hist.counts[i] ? (p * total - acc) / hist.counts[i] : 0;
      return hist.lo + (i + frac) * w;
    }
    acc = next;
  }
  return hist.hi;
}
