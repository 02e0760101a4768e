// Checks of what a user types, before anything is sent: a number field's text against the
// control's rules, answered in the control's own words. Depends on: nothing.

// Numbers as people write them: at most 6 significant digits, no exponent for ordinary sizes.
export const show = (x) => (Math.abs(x) >= 1e6 || (x !== 0 && Math.abs(x) < 1e-4) ? x.toPrecision(3) : String(+x.toPrecision(6)));

// What a control accepts: label (the control's words), min/max (inclusive unless minOpen/maxOpen),
// integer, odd, unit (appended to numbers, e.g. "°").
// Returns {value} or {error: a sentence}. `text` is the field's text; `bad` is true when the
// browser itself could not read it (input.validity.badInput: letters in a number field).
export function checkNumber(text, spec, bad = false) {
  const { label, min = -Infinity, max = Infinity, minOpen = false, maxOpen = false, integer = false, odd = false, unit = '' } = spec;
  const t = String(text ?? '').trim();
  const u = (x) => `${show(x)}${unit}`;
  const range = () => {
    if (Number.isFinite(min) && Number.isFinite(max)) {
      if (!minOpen && !maxOpen) return `between ${u(min)} and ${u(max)}`;
      return `${minOpen ? 'more than' : 'at least'} ${u(min)} and ${maxOpen ? 'less than' : 'at most'} ${u(max)}`;
    }
    if (Number.isFinite(min)) return `${minOpen ? 'more than' : 'at least'} ${u(min)}`;
    if (Number.isFinite(max)) return `${maxOpen ? 'less than' : 'at most'} ${u(max)}`;
    return '';
  };
  const kind = odd ? 'an odd whole number' : integer ? 'a whole number' : 'a number';
  const wants = `${label} needs ${kind}${range() ? ' ' + range() : ''}`;
  if (bad || t === '') return { error: `${wants}.` };
  const x = Number(t);
  if (!Number.isFinite(x)) return { error: `“${t}” is not a number: ${wants}.` };
  const below = minOpen ? x <= min : x < min;
  const above = maxOpen ? x >= max : x > max;
  if (below || above) return { error: `${label} must be ${range()} (not ${u(x)}).` };
  if ((integer || odd) && !Number.isInteger(x)) return { error: `${label} must be a whole number (not ${show(x)}).` };
  if (odd && x % 2 === 0) {
    const near = [x - 1, x + 1].filter((y) => y >= min && y <= max).map(show).join(' or ');
    return { error: `${label} must be odd${near ? `: ${near}` : ''} (not ${show(x)}).` };
  }
  return { value: x };
}

// A list of numbers ("80, 140"); every item must pass `spec`. Returns {value: [...]} or {error}.
export function checkList(text, spec) {
  const items = String(text ?? '').split(/[\s,;]+/).filter(Boolean);
  const out = [];
  for (const item of items) {
    const r = checkNumber(item, spec);
    if (r.error) return r;
    out.push(r.value);
  }
  return { value: out };
}
