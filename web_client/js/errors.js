// Messages beside the controls: an API error's "field" (or a client-side check) goes to the page
// element whose data-field is its longest prefix, in the control's words, once; the server's own
// wording stays in the tooltip. Depends on: the page's [data-field] elements and #global-error.
import { show } from './validate.js';

// What each scene field is called on the page.
const LABELS = {
  volume: 'Volume', 'volume.path': 'Volume', 'volume.channel': 'Channel', 'volume.time': 'Time point',
  'volume.spacing': 'Voxel size',
  camera: 'View', 'camera.fov_y_deg': 'Field of view', 'camera.parallel_scale': 'Zoom', 'camera.zoom': 'Zoom',
  render: 'Rendering', 'render.method': 'Method', 'render.mode': 'Mode', 'render.slices': 'Still quality', 'render.target_db': 'Still accuracy',
  'render.iso': 'Iso values', 'render.background': 'Background',
  image: 'Image', 'image.quality': 'JPEG quality', 'image.width': 'Width', 'image.height': 'Height',
  session: 'Session', 'session.motion_budget_ms': 'Smoothness while moving',
  transfer: 'Transfer function', 'transfer.colormap': 'Colour map', 'transfer.chain': 'Filter chain',
  file: 'File', name: 'File name',
};

// The page's words for a field: "transfer.chain[1].sigma" is "Stage 2 sigma".
export function fieldLabel(field) {
  const stage = /^transfer\.chain\[(\d+)\](?:\.(\w+))?/.exec(field || '');
  if (stage) return `Stage ${Number(stage[1]) + 1}${stage[2] ? ' ' + stage[2].replace(/_/g, ' ') : ''}`;
  for (let f = field || ''; f; f = f.replace(/(\.[^.[]*|\[\d+\])$/, '')) {
    if (LABELS[f]) return LABELS[f];
    if (!/[.[]/.test(f)) break;
  }
  return '';
}

const bound = (s) => {
  const x = Number(s);
  return Math.abs(x) >= 1e29 ? null : x;
};

// The volume loaders' technical phrases (renderer/volume) in a microscopist's words, with what to
// do about them.
const PHRASES = [
  [/wrong magic bytes for a TIFF file \(expected [^)]*\)/g,
    'this is not a TIFF image, although its name says so (a different format renamed, or a damaged file): save it from Fiji as TIFF (File › Save As › Tiff…) and open that'],
  [/wrong magic bytes for a NRRD file \(expected [^)]*\)/g,
    'this is not an NRRD file, although its name says so (its first line is not “NRRD000…”)'],
  [/volume\.time picks one \(the first by default\)/g, 'the Time point slider picks one (the first is shown)'],
  [/^z spacing not stored: set equal to the x spacing$/, 'the file stores no z-step: the x size is assumed; type the real one under Voxel size'],
  [/^x\/y spacing not stored: 1 assumed$/, 'the file stores no x/y voxel size: 1 is assumed; type the real one under Voxel size'],
  [/^spacing not stored: 1 1 1 assumed$/, 'the file stores no voxel size: 1 × 1 × 1 is assumed; type the real one under Voxel size'],
];

// A loader's note or message with its technical phrases in plain words (PHRASES).
export function plainWords(text) {
  return PHRASES.reduce((m, [re, words]) => m.replace(re, words), String(text || ''));
}

// A server message in plain words: without the field names it starts with (one or several
// times), with the loaders' phrases said plainly, and with intervals such as "(0, 179]" said as
// "more than 0 and at most 179".
export function plainReason(message) {
  let m = plainWords(message);
  // Also the file name the loaders start with ("'uploads/a.tif': "): the page says which file.
  for (let next; (next = m.replace(/^(?:[A-Za-z_][\w.[\]-]*|'[^']*'): /, '')) !== m;) m = next;
  m = m.replace(/in ([[(])\s*([-+\d.e]+),\s*([-+\d.e]+)\s*([\])])/g, (_, a, lo, hi, b) => {
    const l = bound(lo);
    const h = bound(hi);
    const low = l === null ? '' : `${a === '(' ? 'more than' : 'at least'} ${show(l)}`;
    const high = h === null ? '' : `${b === ')' ? 'less than' : 'at most'} ${show(h)}`;
    if (a === '[' && b === ']' && low && high) return `between ${show(l)} and ${show(h)}`;
    return [low, high].filter(Boolean).join(' and ') || 'any number';
  });
  return m;
}

// An API error as one sentence in the page's words ("Field of view must be more than 0 and at
// most 179").
export function plainMessage(err) {
  const reason = plainReason(err.message);
  const label = fieldLabel(err.field);
  if (!label) return reason.charAt(0).toUpperCase() + reason.slice(1);
  return /^(must|is|has|needs|cannot|does|should|was)\b/.test(reason) ? `${label} ${reason}` : `${label}: ${reason}`;
}

// The container whose data-field is the longest prefix of `field` (at a "." or "[" boundary);
// a message itself (its data-field: the field it is about) holds nothing.
function holderFor(field) {
  let best = null;
  let bestLen = -1;
  for (const el of document.querySelectorAll('[data-field]:not(.field-error)')) {
    const f = el.dataset.field;
    const boundary = field.length === f.length || '.['.includes(field[f.length]);
    if (field.startsWith(f) && boundary && f.length > bestLen) {
      best = el;
      bestLen = f.length;
    }
  }
  return best;
}

// Shows `text` beside the control that owns `field` (its tooltip: `title`), or in the view's
// error bar when no control owns it. A `local` message (a client-side check of what was typed)
// stays until that field is corrected, whatever the server accepts meanwhile.
export function showMessage(field, text, title = '', { local = false } = {}) {
  const holder = field ? holderFor(field) : null;
  if (!holder) {
    const bar = document.getElementById('global-error');
    bar.textContent = text;
    bar.title = title;
    bar.hidden = false;
    return;
  }
  let msg = holder.querySelector(':scope > .field-error');
  if (!msg) {
    msg = document.createElement('p');
    msg.className = 'field-error';
    msg.setAttribute('role', 'alert');
    holder.append(msg);
  }
  msg.textContent = text;
  msg.title = title;
  msg.dataset.field = field;
  msg.classList.toggle('local', local);
  holder.classList.add('has-error');
}

// Shows an API error (or any Error) beside its control in plain words.
export function showError(err) {
  const field = err.field || '';
  showMessage(field, plainMessage(err), field ? `${field}: ${err.message}` : err.message);
}

// Removes the message shown for exactly this field (its value has been corrected): the holder's
// own, or one shown there for this field (a channel row holds its colour map's messages).
export function clearField(field) {
  const holder = holderFor(field);
  const msg = holder?.querySelector(':scope > .field-error');
  if (!holder || (holder.dataset.field !== field && msg?.dataset.field !== field)) return;
  holder.classList.remove('has-error');
  msg?.remove();
}

// Clears the server's errors of the given top-level scene sections (all, local ones included,
// when none are given), once the server has accepted new values for them.
export function clearErrors(sections) {
  for (const el of document.querySelectorAll('.has-error')) {
    const top = el.dataset.field.split(/[.[]/)[0];
    if (sections && (!sections.includes(top) || el.querySelector(':scope > .field-error.local'))) continue;
    el.classList.remove('has-error');
    el.querySelector(':scope > .field-error')?.remove();
  }
  if (!sections) document.getElementById('global-error').hidden = true;
}

// Hides the viewer's error bar (after a frame arrived).
export function clearGlobalError() {
  document.getElementById('global-error').hidden = true;
}
