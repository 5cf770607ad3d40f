// The campaign pages (issue 18): the list of campaigns and one campaign: its members'
// states (each linked to its run page), a summary field against a varied parameter
// with error bars (mean +- sample standard deviation; the paper's Fig. 5 is n against
// friction), and the members' history curves on one plot with each parameter point's
// mean and its +- one standard deviation band. Hash routes:
//   #/campaigns            campaigns        #/campaigns/<id>   one campaign
// Figures carry data-* attributes (points, errorbars, members, groups) for tests.

import uPlot from 'uplot';
import { downloadLink, getJson, request, stream } from './api.js';
import { fill, fmt, h, when } from './dom.js';

const FINAL = new Set(['succeeded', 'failed', 'canceled']);
const palette = ['#1f77b4', '#d62728', '#2ca02c', '#9467bd', '#ff7f0e', '#8c564b', '#e377c2', '#17becf'];

// What a kind's history plot shows by default (x, y), as on the run pages.
const DEFAULT_CURVE = {
  oedometer: ['axial_strain', 'axial_stress'],
  deposition: ['time', 'packing_height'],
  radial: ['plate_displacement', 'plate_force'],
  scene: ['time', 'kinetic_energy'],
};
// What a kind's field plot shows first.
const DEFAULT_FIELD = { deposition: 'number_density', oedometer: 'breakage_rate', radial: 'peak_force' };

function ticks(u, splits) {
  return splits.map((v) => {
    if (v === null || v === undefined) return '';
    if (v === 0) return '0';
    const a = Math.abs(v);
    return a >= 1e5 || a < 1e-3 ? v.toExponential(1) : String(Number(v.toPrecision(6)));
  });
}

function pointLabel(point, params, skip) {
  return params.filter((p) => p !== skip).map((p) => `${p.slice(1)}=${JSON.stringify(point?.[p])}`).join(', ');
}

function select(id, options, value, label) {
  const s = h('select', { id, 'aria-label': label }, ...options.map((o) => h('option', { value: o, selected: o === value }, o)));
  return s;
}

// ---- the list ---------------------------------------------------------------------------

export function campaignsPage(ui) {
  const abort = new AbortController();
  const tbody = h('tbody');
  const empty = h('p', { class: 'muted', hidden: true }, 'No campaigns yet: POST /campaigns (README: "Campaigns"), ',
    h('code', {}, 'demctl campaign submit FILE'), ' or the Python client.');
  fill(ui.view, h('section', { class: 'campaigns' },
    h('div', { class: 'toolbar' }, h('h1', {}, 'Campaigns'), h('span', { class: 'live muted', id: 'live' }, '')),
    h('table', { class: 'runs-table', id: 'campaigns' },
      h('thead', {}, h('tr', {}, ...['Campaign', 'State', 'Progress', 'Members', 'Parameters', 'Owner', 'Submitted'].map((t) => h('th', {}, t)))),
      tbody),
    empty));
  const row = (k) => h('tr', { 'data-id': k.id, 'data-state': k.state },
    h('td', {}, h('a', { href: `#/campaigns/${k.id}` }, k.name || k.id), k.name ? h('div', { class: 'muted id' }, k.id) : null),
    h('td', {}, ui.stateBadge(k.state)),
    h('td', {}, ui.progressBar(k.progress, k.state)),
    h('td', {}, `${k.finished}/${k.members_total}`,
      k.counts?.failed ? h('span', { class: 'error small' }, ` · ${k.counts.failed} failed`) : null),
    h('td', { class: 'small' }, [...(k.parameters || []), k.seeds?.length ? `${k.seeds.length} seed(s)` : null].filter(Boolean).join(', ')),
    h('td', {}, k.owner),
    h('td', {}, when(k.created_at)));
  let timer = null;
  async function load() {
    try {
      const out = await getJson('/campaigns?limit=100', { signal: abort.signal });
      fill(tbody, ...out.campaigns.map(row));
      empty.hidden = out.campaigns.length > 0;
    } catch (e) {
      if (!abort.signal.aborted) ui.say(ui.problemText(e));
    }
  }
  // Live: any member's state or progress change reloads the list (at most every 1 s).
  stream('/events', (event) => {
    if (event === 'ready') return void load();
    if (timer) return;
    timer = setTimeout(() => { timer = null; load(); }, 1000);
  }, { signal: abort.signal, onState: (s) => { const l = document.getElementById('live'); if (l) l.textContent = s === 'live' ? '● live' : s; } });
  return { dispose: () => { abort.abort(); clearTimeout(timer); } };
}

// ---- one campaign ---------------------------------------------------------------------------

export function campaignPage(id, ui) {
  const abort = new AbortController();
  let k = null;
  let stats = null;
  let fieldChart = null;
  let curveChart = null;
  const head = h('div', { class: 'run-head' });
  const fieldBox = h('div', { class: 'plots campaign-plots', id: 'field-plot' });
  const curveBox = h('div', { class: 'plots campaign-plots', id: 'curve-plot' });
  const fieldControls = h('div', { class: 'toolbar small' });
  const curveControls = h('div', { class: 'toolbar small' });
  const membersBody = h('tbody');
  const requestBox = h('pre', { class: 'spec' });
  fill(ui.view, h('section', { class: 'campaign', 'data-id': id }, head,
    h('h2', {}, 'A summary field against a varied parameter'), fieldControls, fieldBox,
    h('h2', {}, 'History curves of the members, mean and band'), curveControls, curveBox,
    h('h2', {}, 'Members'),
    h('table', { class: 'runs-table', id: 'members' },
      h('thead', {}, h('tr', {}, ...['Run', 'Stage', 'Point', 'Seed', 'State', 'Progress', ''].map((t) => h('th', {}, t)))), membersBody),
    h('details', { class: 'spec-box' }, h('summary', {}, 'The request'), requestBox)));

  function renderHead() {
    const actions = [];
    if (k.finished < k.members_total)
      actions.push(h('button', { type: 'button', class: 'cancel', id: 'cancel-campaign', onclick: async () => {
        try { await request(`/campaigns/${id}/cancel`, { method: 'POST' }); refresh(); } catch (e) { ui.say(ui.problemText(e)); }
      } }, 'Cancel campaign'));
    else
      actions.push(h('button', { type: 'button', onclick: async () => {
        if (!confirm(`Delete campaign ${id}, its ${k.members_total} runs and their files?`)) return;
        try { await request(`/campaigns/${id}`, { method: 'DELETE' }); location.hash = '#/campaigns'; } catch (e) { ui.say(ui.problemText(e)); }
      } }, 'Delete campaign'));
    const counts = Object.entries(k.counts || {}).filter(([, n]) => n > 0).map(([s, n]) => `${n} ${s}`).join(', ');
    const links = [['table.csv', `/campaigns/${id}/table?format=csv`], ['table.json', `/campaigns/${id}/table`], ['stats.json', `/campaigns/${id}/stats`]];
    fill(head,
      h('h1', {}, k.name || k.id, ' ', ui.stateBadge(k.state)),
      h('div', { class: 'meta' }, ui.progressBar(k.progress, k.state),
        h('span', { id: 'campaign-counts' }, `${k.finished}/${k.members_total} finished · ${counts}`),
        h('span', {}, ` · ${Object.values(k.kinds || {}).join(' then ')} · owner ${k.owner} · submitted ${when(k.created_at)}`)),
      h('div', { class: 'links' }, ...links.map(([t, p]) => { const a = h('a', { class: 'button' }, t); downloadLink(a, p, `${id}-${t}`); return a; })),
      h('div', { class: 'actions' }, ...actions));
    fill(membersBody, ...k.members.map((m) => h('tr', { 'data-id': m.id, 'data-state': m.state },
      h('td', {}, h('a', { href: `#/runs/${m.id}`, class: 'member-link' }, m.id.slice(0, 12))),
      h('td', {}, m.stage === 'then' ? `then (${m.kind})` : m.kind),
      h('td', { class: 'small' }, pointLabel(m.point, k.parameters) || '—'),
      h('td', {}, m.seed ?? ''),
      h('td', {}, ui.stateBadge(m.state), m.error ? h('div', { class: 'error small', title: m.error }, m.error.slice(0, 100)) : null),
      h('td', {}, ui.progressBar(m.progress, m.state)),
      h('td', {}, m.sample_run ? h('a', { href: `#/runs/${m.sample_run}`, class: 'small' }, 'its sample') : null))));
    requestBox.textContent = JSON.stringify(k.request, null, 2);
  }

  // -- the field plot: mean +- sd of a summary field against one varied parameter; one
  // series per combination of the other parameters.
  const fieldState = { stage: null, field: null, param: null };
  function renderFieldControls() {
    const stages = [...new Set(stats.groups.map((g) => g.stage))];
    if (!stages.includes(fieldState.stage)) fieldState.stage = stages[0];
    const fields = [...new Set(stats.groups.filter((g) => g.stage === fieldState.stage).flatMap((g) => Object.keys(g.fields)))];
    const kind = k.kinds?.[fieldState.stage];
    if (!fields.includes(fieldState.field)) fieldState.field = fields.includes(DEFAULT_FIELD[kind]) ? DEFAULT_FIELD[kind] : fields[0];
    if (!k.parameters.includes(fieldState.param)) fieldState.param = k.parameters[0];
    const stageSel = select('field-stage', stages, fieldState.stage, 'stage');
    const fieldSel = select('field-name', fields, fieldState.field, 'summary field');
    const paramSel = select('field-param', k.parameters, fieldState.param, 'parameter');
    stageSel.onchange = () => { fieldState.stage = stageSel.value; renderFieldControls(); drawField(); };
    fieldSel.onchange = () => { fieldState.field = fieldSel.value; drawField(); };
    paramSel.onchange = () => { fieldState.param = paramSel.value; drawField(); };
    fill(fieldControls, stages.length > 1 ? [h('label', {}, 'stage '), stageSel] : null,
      h('label', {}, 'field '), fieldSel, h('label', {}, ' against '), paramSel);
  }

  function drawField() {
    fieldChart?.plot.destroy();
    fieldChart = null;
    if (!k.parameters.length) return fill(fieldBox, h('p', { class: 'muted' }, 'This campaign varies no parameter (an ensemble of seeds): see the statistics and the curves below.'));
    const { stage, field, param } = fieldState;
    const groups = stats.groups.filter((g) => g.stage === stage);
    const numeric = groups.every((g) => typeof g.point[param] === 'number');
    const values = [...new Set(groups.map((g) => JSON.stringify(g.point[param])))].map((s) => JSON.parse(s));
    if (numeric) values.sort((a, b) => a - b);
    const xs = numeric ? values : values.map((_, i) => i);
    const xIndex = new Map(values.map((v, i) => [JSON.stringify(v), i]));
    const seriesKey = (g) => pointLabel(g.point, k.parameters, param);
    const keys = [...new Set(groups.map(seriesKey))];
    const means = keys.map(() => xs.map(() => null));
    const sds = keys.map(() => xs.map(() => null));
    const counts = keys.map(() => xs.map(() => 0));
    for (const g of groups) {
      const s = keys.indexOf(seriesKey(g));
      const i = xIndex.get(JSON.stringify(g.point[param]));
      const f = g.fields[field];
      if (!f || f.mean === null) continue;
      means[s][i] = f.mean;
      sds[s][i] = f.std;
      counts[s][i] = f.count;
    }
    const box = h('figure', { class: 'plot', 'data-plot': 'campaign-field' });
    const points = means.flat().filter((v) => v !== null).length;
    box.dataset.points = String(points);
    box.append(h('figcaption', {}, `${field} against ${param} `, h('span', { class: 'plot-count muted' },
      `(${points} point${points === 1 ? '' : 's'}: mean of the succeeded members, bars ± one sample standard deviation)`)));
    fill(fieldBox, box);
    let bars = 0;
    const opts = {
      width: Math.max(360, fieldBox.clientWidth || 640), height: 320,
      scales: { x: { time: false, range: (u, lo, hi) => { const p = (hi - lo) * 0.08 || Math.abs(lo) * 0.1 || 0.5; return [lo - p, hi + p]; } },
        // The y range holds the bars too.
        y: { range: () => {
          const lo = [], hi = [];
          means.forEach((m, s) => m.forEach((v, i) => { if (v !== null) { lo.push(v - (sds[s][i] || 0)); hi.push(v + (sds[s][i] || 0)); } }));
          if (!lo.length) return [0, 1];
          const a = Math.min(...lo), b = Math.max(...hi), p = (b - a) * 0.1 || Math.abs(a) * 0.05 || 1;
          return [a - p, b + p];
        } } },
      axes: [
        { label: param, stroke: '#333', grid: { stroke: '#eee' }, values: numeric ? ticks : (u, sp) => sp.map((v) => (Number.isInteger(v) && values[v] !== undefined ? JSON.stringify(values[v]) : '')) },
        { label: field, stroke: '#333', grid: { stroke: '#eee' }, size: 80, values: ticks },
      ],
      series: [{ label: param }, ...keys.map((key, s) => ({
        label: key || field, stroke: palette[s % palette.length], width: 1.5, spanGaps: true,
        points: { show: true, size: 8, fill: palette[s % palette.length] },
        value: (u, v) => (v === null ? '' : fmt(v)),
      }))],
      hooks: {
        draw: [(u) => {
          const ctx = u.ctx;
          bars = 0;
          ctx.save();
          ctx.lineWidth = 1.5 * devicePixelRatio;
          means.forEach((m, s) => {
            ctx.strokeStyle = palette[s % palette.length];
            m.forEach((v, i) => {
              const sd = sds[s][i];
              if (v === null || sd === null || sd === undefined) return;
              const x = u.valToPos(xs[i], 'x', true);
              const y0 = u.valToPos(v - sd, 'y', true), y1 = u.valToPos(v + sd, 'y', true);
              const cap = 5 * devicePixelRatio;
              ctx.beginPath();
              ctx.moveTo(x, y0); ctx.lineTo(x, y1);
              ctx.moveTo(x - cap, y0); ctx.lineTo(x + cap, y0);
              ctx.moveTo(x - cap, y1); ctx.lineTo(x + cap, y1);
              ctx.stroke();
              bars++;
            });
          });
          ctx.restore();
          box.dataset.errorbars = String(bars);
        }],
      },
      legend: { show: true },
    };
    const plot = new uPlot(opts, [xs, ...means], box);
    box.uplot = plot;
    box.bars = { means, sds, counts, values };
    const groupsNote = groups.filter((g) => g.failed > 0).map((g) => `${pointLabel(g.point, k.parameters)}: ${g.failed} failed`);
    if (groupsNote.length) box.append(h('p', { class: 'plot-note' }, `Not averaged: ${groupsNote.join('; ')}.`));
    fieldChart = { box, plot };
  }

  // -- the curves: every member's curve (thin), each point's mean (thick) and band.
  const curveState = { stage: null, x: null, y: null };
  function renderCurveControls() {
    const stages = Object.keys(k.kinds || {});
    if (!stages.includes(curveState.stage)) curveState.stage = stages.includes('then') ? 'then' : stages[0];
    const kind = k.kinds[curveState.stage];
    const cols = [...new Set(k.members.filter((m) => m.stage === curveState.stage).flatMap((m) => m.history_columns || []))];
    const [dx, dy] = DEFAULT_CURVE[kind] || ['time', 'kinetic_energy'];
    curveState.x ??= dx;
    curveState.y ??= dy;
    const known = cols.length ? cols : [...new Set([dx, dy, 'time', 'kinetic_energy'])];
    const stageSel = select('curve-stage', stages, curveState.stage, 'stage');
    const xSel = select('curve-x', known, curveState.x, 'x column');
    const ySel = select('curve-y', known, curveState.y, 'y column');
    stageSel.onchange = () => { curveState.stage = stageSel.value; curveState.x = null; curveState.y = null; renderCurveControls(); drawCurves(); };
    xSel.onchange = () => { curveState.x = xSel.value; drawCurves(); };
    ySel.onchange = () => { curveState.y = ySel.value; drawCurves(); };
    fill(curveControls, stages.length > 1 ? [h('label', {}, 'stage '), stageSel] : null,
      h('label', {}, 'column '), ySel, h('label', {}, ' against '), xSel);
  }

  async function drawCurves() {
    const { stage, x, y } = curveState;
    let hist;
    try {
      hist = await getJson(`/campaigns/${id}/history?${new URLSearchParams({ column: y, x, stage, points: '201' })}`, { signal: abort.signal });
    } catch (e) {
      if (!abort.signal.aborted) fill(curveBox, h('p', { class: 'error' }, ui.problemText(e)));
      return;
    }
    curveChart?.plot.destroy();
    curveChart = null;
    const data = [hist.x_values];
    const series = [{ label: x }];
    const bands = [];
    let members = 0;
    hist.groups.forEach((g, gi) => {
      const colour = palette[gi % palette.length];
      for (const m of g.members) {
        data.push(m.values);
        series.push({ label: `seed ${m.seed}`, stroke: colour + '55', width: 1, points: { show: false }, spanGaps: false });
        members++;
      }
      const hi = g.mean.map((v, i) => (v === null || g.std[i] === null ? null : v + g.std[i]));
      const lo = g.mean.map((v, i) => (v === null || g.std[i] === null ? null : v - g.std[i]));
      data.push(hi, lo, g.mean);
      const base = series.length;
      series.push({ label: 'mean + sd', stroke: 'transparent', points: { show: false } },
        { label: 'mean − sd', stroke: 'transparent', points: { show: false } },
        { label: `mean ${pointLabel(g.point, k.parameters) || ''}`.trim(), stroke: colour, width: 2.5, points: { show: false } });
      bands.push({ series: [base, base + 1], fill: colour + '26' });
    });
    const box = h('figure', { class: 'plot', 'data-plot': 'campaign-curves', 'data-members': String(members),
      'data-groups': String(hist.groups.length), 'data-grid': String(hist.x_values.length) });
    box.append(h('figcaption', {}, `${y} against ${x} (${stage} stage) `,
      h('span', { class: 'plot-count muted' }, `${members} member curve${members === 1 ? '' : 's'} of succeeded runs`)));
    const legend = h('p', { class: 'plot-note' }, ...hist.groups.map((g, gi) => h('span', { class: 'legend-item' },
      h('span', { class: 'swatch', style: `background:${palette[gi % palette.length]}` }), ` ${pointLabel(g.point, k.parameters) || 'all members'} (${g.members.length}) `)));
    fill(curveBox, box);
    if (!hist.x_values.length) {
      box.append(h('p', { class: 'muted' }, 'No succeeded member yet.'));
      return;
    }
    const plot = new uPlot({
      width: Math.max(360, curveBox.clientWidth || 640), height: 340,
      scales: { x: { time: false } },
      axes: [{ label: x, stroke: '#333', grid: { stroke: '#eee' }, values: ticks },
        { label: y, stroke: '#333', grid: { stroke: '#eee' }, size: 80, values: ticks }],
      series, bands, legend: { show: false },
    }, data, box);
    box.uplot = plot;
    box.append(legend, h('p', { class: 'plot-note' }, `Thin: each member; thick: the mean per parameter point; shaded: ± one sample standard deviation. Grid: ${hist.grid.rule}.`));
    curveChart = { box, plot };
  }

  async function refresh() {
    try {
      k = await getJson(`/campaigns/${id}`, { signal: abort.signal });
      // The members' history columns, for the curve selectors (one request per stage).
      for (const stage of Object.keys(k.kinds || {})) {
        const m = k.members.find((x) => x.stage === stage && x.state === 'succeeded');
        if (m) {
          const run = await getJson(`/runs/${m.id}`, { signal: abort.signal });
          k.members.filter((x) => x.stage === stage).forEach((x) => { x.history_columns = run.history_columns; });
        }
      }
      stats = await getJson(`/campaigns/${id}/stats`, { signal: abort.signal });
    } catch (e) {
      if (!abort.signal.aborted) fill(head, h('h1', {}, id), h('p', { class: 'error' }, ui.problemText(e)));
      return;
    }
    renderHead();
    renderFieldControls();
    drawField();
    renderCurveControls();
    await drawCurves();
  }
  let timer = null;
  (async () => {
    await refresh();
    if (!k || k.finished === k.members_total) return;
    // Live while members run: a member's state change redraws the page (at most every 2 s).
    const mine = new Set(k.members.map((m) => m.id));
    stream('/events', (event, data) => {
      if (event !== 'state' || !mine.has(data?.id) || timer) return;
      timer = setTimeout(async () => {
        timer = null;
        await refresh();
      }, 2000);
    }, { signal: abort.signal });
  })();
  return { dispose: () => { abort.abort(); clearTimeout(timer); fieldChart?.plot.destroy(); curveChart?.plot.destroy(); } };
}
