// The client's copy of the scene (CONTRACT.md "Scene JSON") and its form in the URL
// (#scene=<base64url JSON>). Depends on: nothing.

// The parts of a scene that a link carries; of `image`, what is drawn into it (the overlays and
// the JPEG quality): its size and format belong to the window that opens it.
const LINK_KEYS = ['volume', 'camera', 'transfer', 'render', 'channels', 'clip', 'image'];
const LINK_IMAGE_KEYS = ['scale_bar', 'axes', 'box', 'quality'];

// The scene section `k` as a link holds it (undefined: not held).
function linkPart(k, v) {
  if (k !== 'image' || !v || typeof v !== 'object') return v;
  const out = {};
  for (const i of LINK_IMAGE_KEYS) if (v[i] !== undefined) out[i] = v[i];
  return Object.keys(out).length ? out : undefined;
}

// The contract's example scene on the demo volume with a grey ramp, drawn by the method the
// server finds fastest at good accuracy (`auto`). Zoom 1.6 rather than 1:
// zoom 1 fits the box's bounding sphere, and a specimen rarely fills its stack's corners.
export function defaultScene() {
  return {
    volume: { path: 'demo', channel: 0 },
    camera: { azimuth_deg: 30, elevation_deg: 20, zoom: 1.6, projection: 'perspective' },
    transfer: { chain: [], colormap: [[0, 0, 0, 0, 0], [255, 1, 1, 1, 0.2]] },
    render: { method: 'auto', slices: 0, mode: 'composite', background: [0, 0, 0] },
    // No composite and no clipping unless a link or the server's defaults say so (session.js takes
    // the server's channels for a multi-channel volume opened without a link).
    channels: [],
    clip: { box: null },
    image: { width: 512, height: 512, format: 'jpeg', quality: 90 },
  };
}

function toBase64url(text) {
  const bytes = new TextEncoder().encode(text);
  let bin = '';
  for (const b of bytes) bin += String.fromCharCode(b);
  return btoa(bin).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
}

function fromBase64url(s) {
  const b64 = s.replace(/-/g, '+').replace(/_/g, '/');
  const bin = atob(b64 + '='.repeat((4 - (b64.length % 4)) % 4));
  return new TextDecoder().decode(Uint8Array.from(bin, (c) => c.charCodeAt(0)));
}

// The URL fragment that restores the scene's volume, view, transfer function, rendering, channels,
// clip box and overlays.
export function sceneToHash(scene) {
  const part = {};
  for (const k of LINK_KEYS) if (linkPart(k, scene[k]) !== undefined) part[k] = linkPart(k, scene[k]);
  return '#scene=' + toBase64url(JSON.stringify(part));
}

// The scene part a URL fragment carries, or null when there is none; throws a readable Error
// when the fragment is damaged.
export function sceneFromHash(hash) {
  const m = /(?:^#|&)scene=([A-Za-z0-9_-]+)/.exec(hash || '');
  if (!m) return null;
  let part;
  try {
    part = JSON.parse(fromBase64url(m[1]));
  } catch {
    throw new Error('the link’s scene cannot be read (damaged #scene=…)');
  }
  if (!part || typeof part !== 'object' || Array.isArray(part)) throw new Error('the link’s scene is not an object');
  const out = {};
  for (const k of LINK_KEYS) if (linkPart(k, part[k]) !== undefined) out[k] = linkPart(k, part[k]);
  return out;
}

// A deep copy (scenes are plain JSON).
export const clone = (x) => JSON.parse(JSON.stringify(x));

// The default scene with the sections of `part` laid over it, one level deep.
export function withDefaults(part) {
  const s = defaultScene();
  for (const [k, v] of Object.entries(part || {})) {
    s[k] = k === 'camera' || Array.isArray(v) ? v : { ...s[k], ...v };
  }
  return s;
}

// "#rrggbb" for a colour [r, g, b] in 0..1, and back.
export function toHex(rgb) {
  return '#' + rgb.map((c) => Math.round(Math.min(1, Math.max(0, c)) * 255).toString(16).padStart(2, '0')).join('');
}
export function fromHex(hex) {
  return [1, 3, 5].map((i) => +(parseInt(hex.slice(i, i + 2), 16) / 255).toFixed(4));
}
