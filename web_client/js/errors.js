// Shows API errors beside the control that caused them: every control's container carries
// data-field="render.mode" (etc.); an error's "field" goes to the longest matching one.
// Depends on: the page's [data-field] elements and #global-error.

// The container whose data-field is the longest prefix of `field` (at a "." or "[" boundary).
function holderFor(field) {
  let best = null;
  let bestLen = -1;
  for (const el of document.querySelectorAll('[data-field]')) {
    const f = el.dataset.field;
    const boundary = field.length === f.length || '.['.includes(field[f.length]);
    if (field.startsWith(f) && boundary && f.length > bestLen) {
      best = el;
      bestLen = f.length;
    }
  }
  return best;
}

// Shows an error's message beside its control, or in the viewer's error bar when no control
// owns its field (a network failure, a server error).
export function showError(err) {
  const field = err.field || '';
  const text = field ? `${field}: ${err.message}` : err.message;
  const holder = field ? holderFor(field) : null;
  if (!holder) {
    const bar = document.getElementById('global-error');
    bar.textContent = text;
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
  holder.classList.add('has-error');
}

// Clears the errors of the given top-level scene sections (all when none are given), once the
// server has accepted new values for them.
export function clearErrors(sections) {
  for (const el of document.querySelectorAll('.has-error')) {
    const top = el.dataset.field.split(/[.[]/)[0];
    if (sections && !sections.includes(top)) continue;
    el.classList.remove('has-error');
    el.querySelector(':scope > .field-error')?.remove();
  }
  if (!sections) document.getElementById('global-error').hidden = true;
}

// Hides the viewer's error bar (after a frame arrived).
export function clearGlobalError() {
  document.getElementById('global-error').hidden = true;
}
