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
  // An odd size of a few values is said as the values themselves ("3, 5 or 7"), exactly the
  // server's choice, rather than as a range and the two odd neighbours of what was typed.
  const few = odd ? oddValues(min, max, minOpen, maxOpen) : null;
  const kind = odd ? 'an odd whole number' : integer ? 'a whole number' : 'a number';
  const wants = few ? `${label} needs one of ${sayList(few)}` : `${label} needs ${kind}${range() ? ' ' + range() : ''}`;
  if (bad || t === '') return { error: `${wants}.` };
  const x = Number(t);
  if (!Number.isFinite(x)) return { error: `“${t}” is not a number: ${wants}.` };
  if (few && !few.includes(x)) return { error: `${label} must be ${sayList(few)} (not ${u(x)}).` };
  const below = minOpen ? x <= min : x < min;
  const above = maxOpen ? x >= max : x > max;
  if (below || above) return { error: `${label} must be ${range()} (not ${u(x)}).` };
  if ((integer || odd) && !Number.isInteger(x)) return { error: `${label} must be a whole number (not ${show(x)}).` };
  if (odd && x % 2 === 0) {
    const near = [x - 1, x + 1].filter((y) => y >= min && y <= max).map(show);
    const nearest = near.length > 1 ? `: the nearest are ${near.join(' and ')}` : near.length ? `: the nearest is ${near[0]}` : '';
    return { error: `${label} must be odd, ${range()}${nearest} (not ${show(x)}).` };
  }
  return { value: x };
}

// The odd whole numbers in the range when there are at most five of them, else null.
function oddValues(min, max, minOpen, maxOpen) {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return null;
  const out = [];
  for (let x = Math.ceil(min); x <= max && out.length <= 5; x++) {
    if (x % 2 !== 0 && !(minOpen && x === min) && !(maxOpen && x === max)) out.push(x);
  }
  return out.length && out.length <= 5 ? out : null;
}

// "3, 5 or 7".
const sayList = (xs) => (xs.length > 1 ? `${xs.slice(0, -1).map(show).join(', ')} or ${show(xs.at(-1))}` : show(xs[0]));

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
