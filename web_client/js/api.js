// The HTTP API v1 of ivie-server (CONTRACT.md, docs/api.md) as async functions.
// Depends on: the browser's fetch; a 401 dispatches "ivie:unauthorized" (auth.js shows the
// token page).

// An error answer {"error": {"code", "message", "field"}} or a network failure.
export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.status = status;
    this.code = code;
    this.field = field || '';
  }
}

// Turns a non-2xx response into an ApiError, keeping the server's field when it gives one.
async function failure(res) {
  let body = null;
  try {
    body = await res.json();
  } catch {
    // Not JSON (a proxy's page, say): the status line is all there is.
  }
  const e = body && body.error;
  // No or an expired credential: the page asks for the token (auth.js).
  if (res.status === 401 && typeof window !== 'undefined') {
    window.dispatchEvent(new CustomEvent('ivie:unauthorized', { detail: e || {} }));
  }
  if (e) return new ApiError(res.status, e.code || '', e.message || res.statusText, e.field || '');
  return new ApiError(res.status, 'http_' + res.status, `${res.status} ${res.statusText}`, '');
}

async function call(method, path, body, signal, headers = {}) {
  const init = { method, signal, headers: { ...headers } };
  if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers['Content-Type'] = 'application/json';
  }
  let res;
  try {
    res = await fetch(path, init);
  } catch (err) {
    if (err.name === 'AbortError') throw err;
    throw new ApiError(0, 'network', 'the server cannot be reached', '');
  }
  if (!res.ok) throw await failure(res);
  return res;
}

async function json(method, path, body) {
  const res = await call(method, path, body);
  return res.status === 204 ? null : res.json();
}

const session = (id) => `/api/v1/sessions/${encodeURIComponent(id)}`;

// GET /healthz.
export const health = () => json('GET', '/healthz');
// GET /api/v1/volumes: the list of volumes (accepts a bare array or {"volumes": [...]}).
export async function volumes() {
  const v = await json('GET', '/api/v1/volumes');
  return Array.isArray(v) ? v : v.volumes || [];
}
// POST /api/v1/sessions with a scene; resolves to the session id.
export async function createSession(scene) {
  return (await json('POST', '/api/v1/sessions', scene)).id;
}
// GET /api/v1/sessions/{id}: the session's scene as the server holds it.
export const getSession = (id) => json('GET', session(id));
// The header that numbers a page's patches (see patchedFrame).
const seqHeader = (seq) => (seq === undefined ? {} : { 'X-Ivie-Seq': String(seq) });
// PATCH /api/v1/sessions/{id} with part of a scene (`seq`: see patchedFrame); resolves to the
// server's answer.
export async function patchSession(id, patch, seq) {
  const res = await call('PATCH', session(id), patch, undefined, seqHeader(seq));
  return res.status === 204 ? null : res.json();
}
// DELETE /api/v1/sessions/{id}, also on page unload (keepalive lets it outlive the page).
export function deleteSession(id) {
  return fetch(session(id), { method: 'DELETE', keepalive: true }).catch(() => {});
}
// GET .../histogram of the filtered volume.
export const histogram = (id) => json('GET', `${session(id)}/histogram`);
// GET .../boundary-histogram: boundary voxels' histogram and the iso-values found; `channel`:
// that entry of the scene's `channels` (omitted: the server's default, entry 0).
export const boundaryHistogram = (id, channel) =>
  json('GET', `${session(id)}/boundary-histogram${channel === undefined ? '' : `?channel=${channel}`}`);

// GET .../slice?axis=x|y|z&index=N&width=W: one classified voxel plane (PNG).
export const slice = (id, axis, index, width) =>
  call('GET', `${session(id)}/slice?${new URLSearchParams({ axis, index: String(index), width: String(width) })}`);

// The numbers a frame carries in its headers (NaN where the server leaves one out).
function frameInfo(res, blob, started) {
  const num = (h) => {
    const v = res.headers.get(h);
    return v === null ? NaN : Number(v);
  };
  return {
    blob,
    slices: num('X-Ivie-Slices'),
    estimatedDb: num('X-Ivie-Estimated-Db'),
    renderMs: num('X-Ivie-Render-Ms'),
    sceneVersion: num('X-Ivie-Scene-Version'),
    scale: num('X-Ivie-Scale'),
    chainMs: num('X-Ivie-Chain-Ms'),
    etag: res.headers.get('ETag') || '',
    method: res.headers.get('X-Ivie-Method') || '',
    // A pyramid's level drawn (0 the finest; NaN for a file without levels).
    level: num('X-Ivie-Level'),
    // What the server drew (a waiting motion request may be answered with the newer still).
    motion: res.headers.has('X-Ivie-Motion') ? res.headers.get('X-Ivie-Motion') === '1' : null,
    // A progressive still's fast frame: the refined still is drawn meanwhile.
    refining: res.headers.get('X-Ivie-Refining') === '1',
    latencyMs: performance.now() - started,
  };
}

// The frame query: a motion frame at its render size (upscale=0), which the page's <img>
// scales up, so that the server's budget goes to rendering rather than to encoding pixels that
// a scale-up made.
// A still asked for progressively (progressive=1) may be answered by a fast frame of the view
// first (refining: true); asking for the still again then gets the refined one.
function frameQuery(motion, progressive) {
  if (motion) return new URLSearchParams({ motion: '1', upscale: '0' });
  return new URLSearchParams(progressive ? { motion: '0', progressive: '1' } : { motion: '0' });
}

// GET .../frame?motion=0|1 (format optional): the image and its headers.
export async function frame(id, { motion = false, progressive = false, format = '' } = {}) {
  const started = performance.now();
  const q = frameQuery(motion, progressive);
  if (format) q.set('format', format);
  const res = await call('GET', `${session(id)}/frame?${q}`);
  return frameInfo(res, await res.blob(), started);
}

// POST .../frame?motion=0|1 with a scene patch in the body: one round trip that applies the
// patch and answers the frame of the patched scene (a refused patch changes nothing). `seq`
// numbers the patches of this page (X-Ivie-Seq): the server skips each section that a newer patch
// has already set, so two requests in flight cannot undo each other.
export async function patchedFrame(id, patch, { motion = false, progressive = false, seq } = {}) {
  const started = performance.now();
  const q = frameQuery(motion, progressive);
  const res = await call('POST', `${session(id)}/frame?${q}`, patch, undefined, seqHeader(seq));
  return frameInfo(res, await res.blob(), started);
}

// POST /api/v1/render: one stateless image of a full scene.
export async function render(scene, signal) {
  const started = performance.now();
  const res = await call('POST', '/api/v1/render', scene, signal);
  return frameInfo(res, await res.blob(), started);
}
