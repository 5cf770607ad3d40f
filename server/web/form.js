// A form generated from a run kind's JSON Schema (GET /schemas/{kind}): nested
// objects as fieldsets, numbers, integers, booleans, enums and strings as inputs
// with the schema's default as placeholder and its description as help; arrays and
// other shapes as JSON text. Only the fields the user filled are sent (an absent
// key takes its default, so the spec stays as short as the user wrote it). Each
// field knows its JSON pointer, so a 422's errors[].pointer lands next to it.

import { h } from './dom.js';

function decodePointerToken(t) {
  return t.replace(/~1/g, '/').replace(/~0/g, '~');
}
function encodePointerToken(t) {
  return String(t).replace(/~/g, '~0').replace(/\//g, '~1');
}

// Resolves local "$ref"s ("#/definitions/x/properties/y"); the referring node's own
// keys (description, default) win over the target's.
function resolve(node, root, depth = 0) {
  if (!node || typeof node !== 'object' || !node.$ref || depth > 20) return node || {};
  const ref = node.$ref;
  if (!ref.startsWith('#')) return { ...node, $ref: undefined };
  let target = root;
  for (const tok of ref.slice(1).split('/').filter(Boolean)) target = target?.[decodePointerToken(tok)];
  const { $ref, ...own } = node;
  return { ...resolve(target, root, depth + 1), ...own };
}

function show(v) {
  return typeof v === 'string' && v !== '' ? v : JSON.stringify(v);
}

function fieldKind(s) {
  if (s.const !== undefined) return 'const';
  if (s.type === 'object' && s.properties) return 'object';
  if (s.type === 'boolean') return 'boolean';
  if (Array.isArray(s.enum)) return 'enum';
  if (s.type === 'number' || s.type === 'integer') return 'number';
  if (s.type === 'string') return 'string';
  if (Array.isArray(s.oneOf) && s.oneOf.every((o) => ['string', 'number', 'integer'].includes(o.type))) return 'scalar';
  return 'json';
}

// Builds the form of `schema` into `container`. Returns { value(), setValue(spec),
// showErrors(errors) -> errors that match no field, clearErrors() }.
export function schemaForm(container, schema, { open = [] } = {}) {
  const fields = new Map(); // pointer -> { el, errorEl, read(), write(v), kind, node }
  const groups = new Map(); // pointer -> { el, errorEl }
  let constValues = [];

  function help(node, kind) {
    const parts = [];
    if (node.description) parts.push(node.description);
    if (node.default !== undefined && kind !== 'object') parts.push(`default: ${show(node.default)}`);
    return parts.length ? h('div', { class: 'help' }, parts.join(' · ')) : null;
  }

  function build(node, pointer, key, parent, required) {
    const s = resolve(node, schema);
    const kind = fieldKind(s);
    if (kind === 'const') {
      constValues.push([pointer, s.const]);
      return;
    }
    if (kind === 'object') {
      const errorEl = h('div', { class: 'field-error', role: 'alert' });
      const body = h('div', { class: 'group-body' });
      const isRoot = pointer === '';
      const el = isRoot
        ? h('div', { class: 'group root', 'data-pointer': pointer }, errorEl, body)
        : h(
            'details',
            { class: 'group', 'data-pointer': pointer, open: open.includes(pointer) ? '' : null },
            h('summary', {}, h('span', { class: 'key' }, key), s.description ? h('span', { class: 'summary-help' }, s.description) : null),
            errorEl,
            body,
          );
      groups.set(pointer, { el, errorEl });
      parent.append(el);
      const req = new Set(s.required || []);
      for (const [k, child] of Object.entries(s.properties)) build(child, `${pointer}/${encodePointerToken(k)}`, k, body, req.has(k));
      return;
    }
    const id = `f${fields.size}-${pointer.replace(/[^a-z0-9]+/gi, '-')}`;
    let input;
    let read;
    let write;
    if (kind === 'boolean' || kind === 'enum') {
      const opts = kind === 'boolean' ? [true, false] : s.enum;
      input = h(
        'select',
        { id },
        h('option', { value: '' }, s.default !== undefined ? `(default: ${show(s.default)})` : '(not set)'),
        ...opts.map((o) => h('option', { value: JSON.stringify(o) }, show(o))),
      );
      read = () => (input.value === '' ? undefined : JSON.parse(input.value));
      write = (v) => {
        input.value = v === undefined ? '' : JSON.stringify(v);
      };
    } else {
      // Arrays of numbers ([x, y, z]) fit one line; other JSON gets a text area.
      const multiline = kind === 'json' && !(s.type === 'array' && ['number', 'integer'].includes(resolve(s.items, schema)?.type));
      input = h(multiline ? 'textarea' : 'input', {
        id,
        type: multiline ? null : 'text',
        rows: multiline ? 3 : null,
        spellcheck: 'false',
        inputmode: kind === 'number' ? 'decimal' : null,
        placeholder: s.default !== undefined && s.default !== '' ? show(s.default) : '',
        list: null,
      });
      if (kind === 'scalar') {
        const opts = s.oneOf.flatMap((o) => o.enum || []);
        if (opts.length) {
          const dl = h('datalist', { id: `${id}-list` }, ...opts.map((o) => h('option', { value: o })));
          input.setAttribute('list', dl.id);
          parent.append(dl);
        }
      }
      read = () => {
        const t = input.value.trim();
        if (t === '') return undefined;
        if (kind === 'string') return input.value;
        if (kind === 'number' || kind === 'scalar') {
          const x = Number(t);
          // Not a number: sent as typed, so the server names the problem at this pointer.
          return t !== '' && Number.isFinite(x) ? x : t;
        }
        try {
          return JSON.parse(t);
        } catch {
          try {
            return JSON.parse(`[${t}]`); // "0, 0, -9.81" for an array
          } catch {
            return t;
          }
        }
      };
      write = (v) => {
        input.value = v === undefined ? '' : typeof v === 'string' ? v : JSON.stringify(v);
      };
    }
    const errorEl = h('div', { class: 'field-error', role: 'alert', id: `${id}-err` });
    input.setAttribute('aria-describedby', `${id}-err`);
    input.dataset.pointer = pointer;
    const typeHint = kind === 'json' ? (s.type === 'array' ? 'JSON array' : 'JSON') : s.type || '';
    const row = h(
      'div',
      { class: 'field', 'data-pointer': pointer },
      h('label', { for: id }, h('span', { class: 'key' }, key), required ? h('span', { class: 'req' }, ' *') : null,
        typeHint ? h('span', { class: 'type' }, typeHint) : null),
      input,
      errorEl,
      help(s, kind),
    );
    parent.append(row);
    fields.set(pointer, { el: row, input, errorEl, read, write, kind, node: s });
  }

  container.replaceChildren();
  build(schema, '', '', container, false);

  function set(obj, pointer, v) {
    const toks = pointer.split('/').slice(1).map(decodePointerToken);
    let o = obj;
    toks.forEach((t, i) => {
      if (i === toks.length - 1) o[t] = v;
      else o = o[t] ??= {};
    });
  }
  function get(obj, pointer) {
    let o = obj;
    for (const t of pointer.split('/').slice(1).map(decodePointerToken)) {
      if (o === null || typeof o !== 'object') return undefined;
      o = o[t];
    }
    return o;
  }

  return {
    value() {
      const out = {};
      for (const [p, v] of constValues) set(out, p, v);
      for (const [p, f] of fields) {
        const v = f.read();
        if (v !== undefined) set(out, p, v);
      }
      return out;
    },
    // Fills the fields from a spec; returns the pointers of values no field holds
    // (the raw editor keeps them).
    setValue(spec) {
      for (const [p, f] of fields) f.write(get(spec, p));
      const lost = [];
      const walk = (v, p) => {
        if (fields.has(p) || constValues.some(([c]) => c === p)) return;
        if (v && typeof v === 'object' && !Array.isArray(v) && (groups.has(p) || p === '')) {
          for (const [k, x] of Object.entries(v)) walk(x, `${p}/${encodePointerToken(k)}`);
        } else lost.push(p);
      };
      walk(spec, '');
      return lost;
    },
    clearErrors() {
      for (const f of [...fields.values(), ...groups.values()]) {
        f.errorEl.textContent = '';
        f.el.classList.remove('invalid');
        f.input?.removeAttribute('aria-invalid');
      }
    },
    // Shows each error next to the field of its pointer, or of the nearest enclosing
    // group (an unknown key inside `contact` lands on the contact fieldset); returns
    // those that fit nowhere (the root, or a pointer the schema has no field for).
    showErrors(errors) {
      const rest = [];
      for (const e of errors || []) {
        let p = e.pointer ?? '';
        let target = fields.get(p) || groups.get(p);
        while (!target && p) {
          p = p.slice(0, p.lastIndexOf('/'));
          target = fields.get(p) || (p ? groups.get(p) : null);
        }
        if (!target) {
          rest.push(e);
          continue;
        }
        const prefix = p === (e.pointer ?? '') ? '' : `${e.pointer}: `;
        target.errorEl.textContent = (target.errorEl.textContent ? `${target.errorEl.textContent}; ` : '') + prefix + e.message;
        target.el.classList.add('invalid');
        target.input?.setAttribute('aria-invalid', 'true');
        for (let el = target.el; el; el = el.parentElement) if (el.tagName === 'DETAILS') el.open = true;
      }
      const first = container.querySelector('.invalid');
      first?.scrollIntoView({ block: 'center' });
      (first?.querySelector('input, select, textarea'))?.focus({ preventScroll: true });
      return rest;
    },
  };
}
