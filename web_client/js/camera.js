// Camera maths for the viewer: the contract's orbit shorthand as an explicit camera, arcball
// rotation, pan, zoom and interpolation between views. Depends on: nothing (plain arrays [x,y,z]).

const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const length = (a) => Math.sqrt(dot(a, a));
const normalize = (a) => scale(a, 1 / (length(a) || 1));
const lerp = (a, b, t) => a + (b - a) * t;
const DEG = Math.PI / 180;

// Rotates v by `angle` radians about the unit axis (Rodrigues' formula).
function rotate(v, axis, angle) {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  return add(add(scale(v, c), scale(cross(axis, v), s)), scale(axis, dot(axis, v) * (1 - c)));
}

// The box [0,(n-1)s] of a volume listing entry (dims and spacing arrays).
export function volumeBox(dims, spacing) {
  return { lo: [0, 0, 0], hi: [0, 1, 2].map((i) => Math.max(dims[i] - 1, 0) * (spacing[i] || 1)) };
}

const boxCenter = (box) => scale(add(box.lo, box.hi), 0.5);
const boxRadius = (box) => 0.5 * length(sub(box.hi, box.lo)) || 1;

// CONTRACT.md's orbit shorthand (VTK's Azimuth/Elevation/Zoom) as an explicit camera.
export function orbitCamera(box, { azimuth_deg = 30, elevation_deg = 20, zoom = 1, projection = 'perspective' } = {}) {
  const a = azimuth_deg * DEG;
  const e = elevation_deg * DEG;
  const r = boxRadius(box);
  const d = r / Math.sin(15 * DEG);
  const center = boxCenter(box);
  const eye = add(center, scale([Math.cos(e) * Math.sin(a), Math.sin(e), Math.cos(e) * Math.cos(a)], d));
  const up = [-Math.sin(e) * Math.sin(a), Math.cos(e), -Math.sin(e) * Math.cos(a)];
  const cam = { eye, center, up, projection };
  if (projection === 'orthographic') cam.parallel_scale = r / zoom;
  else cam.fov_y_deg = 30 / zoom;
  return cam;
}

// Any scene camera (orbit or explicit) as an explicit one.
export function explicitCamera(box, cam) {
  if (cam && cam.eye && cam.center && cam.up) return { ...cam };
  return orbitCamera(box, cam || {});
}

// The camera's orthonormal frame: forward (towards the centre), right, true up.
export function frame(cam) {
  const forward = normalize(sub(cam.center, cam.eye));
  const right = normalize(cross(forward, cam.up));
  return { forward, right, up: cross(right, forward) };
}

// Shoemake's arcball: a point in normalised view coordinates (-1..1, y up) on the unit sphere,
// or on the hyperbolic sheet outside it so that the rotation stays smooth at the rim.
function arcballPoint(x, y) {
  const r2 = x * x + y * y;
  return r2 <= 0.5 ? [x, y, Math.sqrt(1 - r2)] : normalize([x, y, 0.5 / Math.sqrt(r2)]);
}

// The camera after dragging from p0 to p1 (normalised view coordinates): the volume turns with
// the pointer, so the camera turns the opposite way about the centre.
export function arcball(cam, p0, p1) {
  const a = arcballPoint(p0[0], p0[1]);
  const b = arcballPoint(p1[0], p1[1]);
  const axisView = cross(a, b);
  const s = length(axisView);
  if (s < 1e-9) return cam;
  const angle = Math.atan2(s, dot(a, b));
  const f = frame(cam);
  const back = scale(f.forward, -1);
  const axis = normalize(add(add(scale(f.right, axisView[0]), scale(f.up, axisView[1])), scale(back, axisView[2])));
  return turn(cam, axis, -angle);
}

// The camera turned by `angle` radians about a world axis through its centre.
export function turn(cam, axis, angle) {
  const offset = rotate(sub(cam.eye, cam.center), axis, angle);
  return { ...cam, eye: add(cam.center, offset), up: normalize(rotate(frame(cam).up, axis, angle)) };
}

// Half the view height in world units at the centre: what one pixel is worth for panning.
function halfHeight(cam) {
  if (cam.projection === 'orthographic') return cam.parallel_scale;
  return length(sub(cam.center, cam.eye)) * Math.tan(0.5 * (cam.fov_y_deg || 30) * DEG);
}

// The camera moved so that the centre follows the pointer by (dx, dy) in normalised view units.
export function pan(cam, dx, dy) {
  const f = frame(cam);
  const h = halfHeight(cam);
  const shift = add(scale(f.right, -dx * h), scale(f.up, -dy * h));
  return { ...cam, eye: add(cam.eye, shift), center: add(cam.center, shift) };
}

// The camera zoomed by `factor` (> 1 is closer): dolly for perspective, scale for orthographic.
export function zoom(cam, factor, box) {
  if (cam.projection === 'orthographic') return { ...cam, parallel_scale: cam.parallel_scale / factor };
  const offset = sub(cam.eye, cam.center);
  const minDist = 0.05 * boxRadius(box);
  const dist = Math.max(length(offset) / factor, minDist);
  return { ...cam, eye: add(cam.center, scale(normalize(offset), dist)) };
}

// Switches projection keeping the view height at the centre the same.
export function withProjection(cam, projection) {
  if (cam.projection === projection) return cam;
  const h = halfHeight(cam);
  const out = { eye: cam.eye, center: cam.center, up: cam.up, projection };
  if (projection === 'orthographic') out.parallel_scale = h;
  else out.fov_y_deg = 30;
  // Perspective keeps the same view height by moving the eye to the matching distance.
  if (projection === 'perspective') {
    const dist = h / Math.tan(15 * DEG);
    out.eye = add(cam.center, scale(normalize(sub(cam.eye, cam.center)), dist));
  }
  return out;
}

// Spherical interpolation of unit vectors.
function slerp(a, b, t) {
  const c = Math.min(1, Math.max(-1, dot(a, b)));
  const omega = Math.acos(c);
  if (omega < 1e-6) return normalize(add(scale(a, 1 - t), scale(b, t)));
  const s = Math.sin(omega);
  return normalize(add(scale(a, Math.sin((1 - t) * omega) / s), scale(b, Math.sin(t * omega) / s)));
}

// The view a fraction t of the way from camera a to b: direction and up turn on the sphere,
// centre, distance and field of view move linearly (both cameras share a's projection).
export function interpolate(a, b, t) {
  const da = sub(a.eye, a.center);
  const db = sub(b.eye, b.center);
  const center = a.center.map((x, i) => lerp(x, b.center[i], t));
  const dir = slerp(normalize(da), normalize(db), t);
  const dist = lerp(length(da), length(db), t);
  const out = { eye: add(center, scale(dir, dist)), center, up: slerp(frame(a).up, frame(b).up, t), projection: a.projection };
  if (a.projection === 'orthographic') out.parallel_scale = lerp(a.parallel_scale, b.parallel_scale ?? a.parallel_scale, t);
  else out.fov_y_deg = lerp(a.fov_y_deg, b.fov_y_deg ?? a.fov_y_deg, t);
  // Keep up orthogonal to the view direction so that the server never sees them parallel.
  const f = normalize(sub(out.center, out.eye));
  out.up = normalize(sub(out.up, scale(f, dot(out.up, f))));
  return out;
}

// Rounds a camera's numbers to 7 significant digits so that URLs stay short (far below a pixel).
export function rounded(cam) {
  const r = (v) => v.map((x) => +x.toPrecision(7));
  const out = { ...cam, eye: r(cam.eye), center: r(cam.center), up: r(cam.up) };
  if (out.fov_y_deg !== undefined) out.fov_y_deg = +out.fov_y_deg.toPrecision(7);
  if (out.parallel_scale !== undefined) out.parallel_scale = +out.parallel_scale.toPrecision(7);
  return out;
}
