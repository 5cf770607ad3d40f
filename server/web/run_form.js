// The run form of dem-server's web page (#/new[/<kind>]): generated from the kind's
// JSON Schema (form.js), or the spec as JSON; the cost of the run estimated on every
// change (POST /runs?dry_run=1); the server's problems shown at their fields. The
// kinds are the server's (GET /service-info), never a list of the page's own.

import { ApiError, getJson, request } from './api.js';
import { duration, fill, fmt, h, when } from './dom.js';
import { schemaForm } from './form.js';

const DRAFT_KEY = 'tube-dem.draft';

// Opens the form on a copy of `spec` (a run's "Edit and resubmit").
export function editAsNewRun(spec) {
  const { kind, ...rest } = spec || {};
  sessionStorage.setItem(DRAFT_KEY, JSON.stringify({ kind, ...rest }));
  location.hash = `#/new/${kind}`;
}

export function newRunPage(kindArg, { view, problemText, kinds }) {
  let draft = null;
  try {
    draft = JSON.parse(sessionStorage.getItem(DRAFT_KEY) || 'null');
  } catch { /* none */ }
  sessionStorage.removeItem(DRAFT_KEY);
  const kind = kinds.includes(kindArg) ? kindArg : draft?.kind && kinds.includes(draft.kind) ? draft.kind : kinds.includes('radial') ? 'radial' : kinds[0];
  const kindSel = h('select', { id: 'kind' }, ...kinds.map((k) => h('option', { value: k, selected: k === kind }, k)));
  kindSel.addEventListener('change', () => { location.hash = `#/new/${kindSel.value}`; });
  const formBox = h('div', { class: 'schema-form', id: 'schema-form' }, h('p', { class: 'muted' }, 'Loading the schema…'));
  const raw = h('textarea', { id: 'raw-spec', class: 'raw', rows: 18, spellcheck: 'false', hidden: true });
  const rawToggle = h('input', { type: 'checkbox', id: 'raw-toggle' });
  const problems = h('div', { class: 'problems', id: 'form-problems', role: 'alert' });
  const submit = h('button', { type: 'submit', id: 'submit-run', class: 'primary' }, 'Submit run');
  // What the run will cost, before it is submitted: POST /runs?dry_run=1 on every
  // change (debounced), from this server's measured speed.
  const costBox = h('div', { class: 'cost', id: 'cost-estimate', 'aria-live': 'polite' }, h('span', { class: 'muted' }, 'Estimating the cost…'));
  const preview = h('code', { class: 'preview', id: 'spec-preview' });
  const formEl = h('form', { id: 'run-form', novalidate: true },
    h('div', { class: 'toolbar' }, h('h1', {}, 'New run'), h('label', { for: 'kind' }, 'kind '), kindSel,
      h('label', { class: 'raw-label' }, rawToggle, ' edit as JSON')),
    h('p', { class: 'muted' }, 'Empty fields take the default shown in grey (SI units). Only what you fill in is sent: ', preview),
    problems, formBox, raw, h('div', { class: 'submit-row' }, costBox, submit));
  fill(view, formEl);
  let form = null;
  let costTimer = null;
  let costSeq = 0;
  const currentBody = () => (raw.hidden ? form.value() : raw.value);
  async function estimateCost() {
    if (!form) return;
    const seq = ++costSeq;
    let body = currentBody();
    if (typeof body === 'string') {
      try { body = JSON.parse(body || '{}'); } catch { fill(costBox, h('span', { class: 'muted' }, 'No estimate: the spec is not JSON.')); return; }
    }
    try {
      const res = await request('/runs?dry_run=1', { method: 'POST', body });
      const out = await res.json();
      if (seq !== costSeq) return;
      const e = out.estimate;
      const wall = e.wall_time_s;
      costBox.dataset.wallSeconds = String(wall);
      costBox.dataset.bodies = String(out.bodies);
      const long = wall > 600;
      fill(costBox,
        h('span', { class: long ? 'cost-value long' : 'cost-value' }, `about ${duration(Math.max(1, wall))}`),
        ` on this server · ${out.bodies} bodies · ${fmt(e.simulated_time_s, 3)} s simulated`,
        h('div', { class: 'muted small', title: e.note }, e.phases.map((p) => `${p.phase}: ${p.basis}`).join('; ')));
      submit.textContent = long ? `Submit run (about ${duration(wall)})` : 'Submit run';
    } catch (err) {
      if (seq !== costSeq) return;
      delete costBox.dataset.wallSeconds;
      submit.textContent = 'Submit run';
      const n = err instanceof ApiError ? (err.problem.errors || []).length : 0;
      fill(costBox, h('span', { class: 'muted' }, n ? `No estimate: the spec has ${n} problem(s) (Submit shows them).` : `No estimate: ${problemText(err)}`));
    }
  }
  const scheduleCost = () => {
    clearTimeout(costTimer);
    costTimer = setTimeout(estimateCost, 500);
  };
  const updatePreview = () => {
    if (form && raw.hidden) preview.textContent = JSON.stringify(form.value());
    scheduleCost();
  };
  formBox.addEventListener('input', updatePreview);
  formBox.addEventListener('change', updatePreview);
  raw.addEventListener('input', scheduleCost);
  (async () => {
    try {
      const schema = await getJson(`/schemas/${kind}`);
      form = schemaForm(formBox, schema, { open: [`/${kind}`] });
      if (draft?.kind === kind) {
        const lost = form.setValue(draft);
        if (lost.length) {
          rawToggle.checked = true;
          raw.value = JSON.stringify(draft, null, 2);
          setRaw(true);
        }
      }
      updatePreview();
      // An oedometer's sample: offer the caller's succeeded depositions.
      const sampleRun = formBox.querySelector('input[data-pointer="/oedometer/sample/run"]');
      if (sampleRun) {
        const deps = await getJson('/runs?kind=deposition&state=succeeded&limit=100');
        const dl = h('datalist', { id: 'deposition-runs' },
          ...deps.runs.map((r) => h('option', { value: r.id }, `${r.name || r.id} (${when(r.finished_at)})`)));
        sampleRun.after(dl);
        sampleRun.setAttribute('list', dl.id);
        sampleRun.placeholder = deps.runs.length ? 'id of a succeeded deposition run' : 'no succeeded deposition run yet';
      }
    } catch (e) {
      fill(formBox, h('p', { class: 'error' }, problemText(e)));
    }
  })();
  function setRaw(on) {
    if (on) {
      if (form && !raw.value) raw.value = JSON.stringify(form.value(), null, 2);
      raw.hidden = false;
      formBox.hidden = true;
      preview.textContent = '(the JSON below)';
    } else {
      try {
        const spec = JSON.parse(raw.value || '{}');
        const lost = form.setValue(spec);
        if (lost.length) {
          fill(problems, h('p', { class: 'error' }, `The form has no field for ${lost.join(', ')}: kept in the JSON editor.`));
          rawToggle.checked = true;
          return;
        }
        raw.value = '';
      } catch (e) {
        fill(problems, h('p', { class: 'error' }, `Not JSON: ${e.message}`));
        rawToggle.checked = true;
        return;
      }
      raw.hidden = true;
      formBox.hidden = false;
      updatePreview();
    }
  }
  rawToggle.addEventListener('change', () => setRaw(rawToggle.checked));
  formEl.addEventListener('submit', async (ev) => {
    ev.preventDefault();
    if (!form) return;
    fill(problems, );
    form.clearErrors();
    let body;
    if (!raw.hidden) {
      body = raw.value;
      try {
        JSON.parse(body);
      } catch (e) {
        fill(problems, h('p', { class: 'error' }, `The spec is not JSON: ${e.message}`));
        return;
      }
    } else body = form.value();
    submit.disabled = true;
    try {
      const res = await request('/runs', { method: 'POST', body });
      const run = await res.json();
      location.hash = `#/runs/${run.id}`;
    } catch (e) {
      const errors = e instanceof ApiError ? e.problem.errors || [] : [];
      let rest = errors;
      if (raw.hidden) rest = form.showErrors(errors);
      fill(problems, h('p', { class: 'error' }, problemText(e)));
      if (rest.length)
        problems.append(h('ul', { class: 'unmatched' }, ...rest.map((x) => h('li', {}, h('code', {}, x.pointer || '(the spec)'), ` ${x.message}`))));
      if (!raw.hidden && errors.length > rest.length) problems.append(h('p', { class: 'muted' }, 'The fields concerned are marked below.'));
    } finally {
      submit.disabled = false;
    }
  });
  return { dispose() { clearTimeout(costTimer); costSeq++; } };
}
