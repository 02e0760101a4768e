// Movie making: camera paths (a 360° orbit, or a path through saved views) and time steps (a
// time-lapse stack's time points, alone or while orbiting), frames rendered at
// still quality by the stateless render endpoint, saved as WebM (MediaRecorder) or a ZIP of PNGs.
// Depends on: api.js, camera.js, zip.js.
import * as api from './api.js';
import { frame, interpolate, turn } from './camera.js';
import { makeZip } from './zip.js';

// n cameras turning once around the view's up axis through its centre (the last frame stops
// one step short of the first so that the movie loops without a repeated frame).
export function orbitPath(cam, n) {
  const axis = frame(cam).up;
  return Array.from({ length: n }, (_, i) => turn(cam, axis, (-2 * Math.PI * i) / n));
}

// n cameras along the saved views, equal time per segment, first and last view included.
export function viewsPath(views, n) {
  if (views.length < 2) throw new Error('save at least two views for a path');
  const segs = views.length - 1;
  return Array.from({ length: n }, (_, i) => {
    const u = n > 1 ? (i / (n - 1)) * segs : 0;
    const k = Math.min(Math.floor(u), segs - 1);
    return interpolate(views[k], views[k + 1], u - k);
  });
}

// The time point of each of n frames over `times` time points: each time point gets an equal
// share of the frames, in order, the first frame at 0 and the last at times - 1 (n >= times).
export function timeSteps(times, n) {
  if (times < 2) throw new Error('this volume has one time point: choose an orbit or a path');
  if (n < times) throw new Error(`a movie over ${times} time points needs at least ${times} frames`);
  return Array.from({ length: n }, (_, i) => Math.floor((i * times) / n));
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// The first MediaRecorder WebM type this browser can write.
function webmType() {
  const types = ['video/webm;codecs=vp9', 'video/webm;codecs=vp8', 'video/webm'];
  return types.find((t) => window.MediaRecorder && MediaRecorder.isTypeSupported(t));
}

// Plays decoded frames onto a canvas at `fps` while MediaRecorder records it: the recorder
// stamps frames by wall-clock time, so frames are rendered first and played at a steady rate.
async function recordWebm(bitmaps, width, height, fps, onProgress, signal) {
  const type = webmType();
  if (!type) throw new Error('this browser cannot record WebM: save a ZIP of frames instead');
  const canvas = Object.assign(document.createElement('canvas'), { width, height });
  const ctx = canvas.getContext('2d');
  ctx.drawImage(bitmaps[0], 0, 0);
  const stream = canvas.captureStream(0);
  const track = stream.getVideoTracks()[0];
  const rec = new MediaRecorder(stream, { mimeType: type, videoBitsPerSecond: 8e6 });
  const chunks = [];
  rec.ondataavailable = (e) => e.data.size && chunks.push(e.data);
  const stopped = new Promise((r) => (rec.onstop = r));
  const started = new Promise((r) => (rec.onstart = r));
  rec.start();
  // Frames drawn before the recorder runs are lost (a loaded machine starts it late: a 4-frame
  // movie came out as a 110-byte header without a frame).
  await started;
  for (let i = 0; i < bitmaps.length; i++) {
    if (signal.aborted) break;
    ctx.drawImage(bitmaps[i], 0, 0);
    track.requestFrame();
    onProgress(0.8 + (0.2 * (i + 1)) / bitmaps.length, `recording frame ${i + 1} of ${bitmaps.length}`);
    await sleep(1000 / fps);
  }
  // The last frame again, so that it gets its full duration and the encoder flushes it (short
  // recordings on a loaded machine otherwise came out without a decodable frame).
  ctx.drawImage(bitmaps[bitmaps.length - 1], 0, 0);
  track.requestFrame();
  await sleep(1000 / fps);
  rec.stop();
  await stopped;
  track.stop();
  return new Blob(chunks, { type: 'video/webm' });
}

// Renders the scene along `cameras` (at the time points `times`, one per camera, when given) and
// returns {blob, name, frames}; onProgress(fraction, text).
export async function makeMovie({ scene, cameras, times, width, height, format, fps, onProgress, signal }) {
  const pngs = [];
  for (let i = 0; i < cameras.length; i++) {
    if (signal.aborted) throw new DOMException('cancelled', 'AbortError');
    const volume = times ? { ...scene.volume, time: times[i] } : scene.volume;
    const s = { ...scene, volume, camera: cameras[i], image: { ...scene.image, width, height, format: 'png' } };
    pngs.push((await api.render(s, signal)).blob);
    const share = format === 'zip' ? 1 : 0.8;
    onProgress((share * (i + 1)) / cameras.length, `rendered frame ${i + 1} of ${cameras.length}`);
  }
  const stamp = new Date().toISOString().replace(/[:.]/g, '-').slice(0, 19);
  if (format === 'zip') {
    const files = await Promise.all(pngs.map(async (b, i) => ({
      name: `frame_${String(i).padStart(4, '0')}.png`,
      bytes: new Uint8Array(await b.arrayBuffer()),
    })));
    return { blob: makeZip(files), name: `ivie-movie-${stamp}.zip`, frames: pngs.length };
  }
  const bitmaps = await Promise.all(pngs.map((b) => createImageBitmap(b)));
  const blob = await recordWebm(bitmaps, width, height, fps, onProgress, signal);
  if (signal.aborted) throw new DOMException('cancelled', 'AbortError');
  return { blob, name: `ivie-movie-${stamp}.webm`, frames: pngs.length };
}
