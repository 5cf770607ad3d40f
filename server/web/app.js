// dem-server's web page: the run list (live over GET /events), a run form generated
// from the kind's JSON Schema (run_form.js), a page per run (spec, summary, log tail, downloads,
// live plots of its history) and a 3-D view of its snapshots. Hash routes:
//   #/                 runs            #/new[/<kind>]   submit a run
//   #/runs/<id>        one run         #/runs/<id>/3d[/<snapshot>]   3-D view
//   #/campaigns        campaigns       #/campaigns/<id>  one campaign (campaigns.js)

import { ApiError, downloadLink, getJson, getText, getToken, onUnauthorised, request, setToken, stream } from './api.js';
import { duration, fill, fmt, h, when } from './dom.js';
import { campaignPage, campaignsPage } from './campaigns.js';
import { RunPlots } from './plots.js';
import { editAsNewRun, newRunPage } from './run_form.js';
import { kindColumns, loadQuantities, loadRunKinds, summaryQuantity } from './quantities.js';

const view = document.getElementById('view');
const banner = document.getElementById('banner');
const FINAL = new Set(['succeeded', 'failed', 'canceled']);
let current = null; // { dispose() } of the page shown
let serviceInfo = null;

// ---- chrome: token field, banner, service info --------------------------------

function say(text, kind = 'error') {
  if (!text) {
    banner.hidden = true;
    return;
  }
  banner.className = `banner ${kind}`;
  banner.textContent = text;
  banner.hidden = false;
}

function problemText(e) {
  if (e instanceof ApiError) return `${e.problem.title || 'Error'} (${e.status}): ${e.problem.detail || e.message}`;
  return String(e?.message || e);
}

const tokenInput = document.getElementById('token');
tokenInput.value = getToken();
document.getElementById('token-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  setToken(tokenInput.value.trim());
  say('');
  loadServiceInfo();
  route();
});
onUnauthorised((p) => {
  say(`${p.detail || 'This server needs an API token'} — enter your token above (it stays in this tab only).`);
  tokenInput.focus();
});

async function loadServiceInfo() {
  try {
    serviceInfo = await getJson('/service-info');
    document.getElementById('version').textContent = `${serviceInfo.version} · engine ${serviceInfo.engine?.version || ''}`;
    const who = serviceInfo.caller;
    document.getElementById('whoami').textContent = who ? `as ${who.owner}${who.admin && getToken() ? ' (admin)' : ''}` : '';
  } catch {
    document.getElementById('whoami').textContent = '';
  }
}

// The kinds this server runs (GET /service-info): none until it has answered.
function serverKinds() {
  return serviceInfo?.run_kinds || [];
}

// ---- router -------------------------------------------------------------------

function route() {
  current?.dispose?.();
  current = null;
  const path = location.hash.replace(/^#/, '') || '/';
  const parts = path.split('/').filter(Boolean).map(decodeURIComponent);
  document.querySelectorAll('[data-nav]').forEach((a) => a.classList.toggle('active',
    (parts[0] === 'new' && a.dataset.nav === 'new') || (!parts.length && a.dataset.nav === 'runs') ||
    (parts[0] === 'campaigns' && a.dataset.nav === 'campaigns')));
  const ui = { view, say, problemText, stateBadge, progressBar };
  if (!parts.length) current = runsPage();
  else if (parts[0] === 'campaigns' && parts[1]) current = campaignPage(parts[1], ui);
  else if (parts[0] === 'campaigns') current = campaignsPage(ui);
  else if (parts[0] === 'new') current = newRunPage(parts[1], { ...ui, kinds: serverKinds() });
  else if (parts[0] === 'runs' && parts[1] && parts[2] === '3d') current = view3dPage(parts[1], parts[3]);
  else if (parts[0] === 'runs' && parts[1]) current = runPage(parts[1]);
  else {
    fill(view, h('p', {}, 'No such page. ', h('a', { href: '#/' }, 'The runs')));
  }
}
window.addEventListener('hashchange', route);

function stateBadge(state) {
  return h('span', { class: `state state-${state}`, 'data-state': state }, state);
}

// Why a queued run waits, in its launcher's words (Slurm: Priority, Resources, ...).
function queueNote(r) {
  if (r.state !== 'queued' || !r.queue_reason) return null;
  const where = r.launcher === 'slurm' ? `in Slurm${r.slurm_job_id ? ` (job ${r.slurm_job_id})` : ''}: ` : '';
  return h('div', { class: 'muted small queue-reason', 'data-reason': r.queue_reason }, `${where}${r.queue_reason}`);
}

function progressBar(p, state) {
  const pct = Math.max(0, Math.min(1, p || 0)) * 100;
  return h(
    'span',
    { class: 'progress', 'data-progress': String(p ?? 0), title: `${pct.toFixed(1)} %` },
    h('span', { class: `bar ${FINAL.has(state) ? 'done' : ''}`, style: `width:${pct.toFixed(1)}%` }),
    h('span', { class: 'pct' }, `${pct.toFixed(1)} %`),
  );
}

function runDuration(r) {
  if (!r.started_at) return '';
  const end = r.finished_at ? new Date(r.finished_at) : new Date();
  return duration((end - new Date(r.started_at)) / 1000);
}

async function cancelRun(id) {
  try {
    await request(`/runs/${id}/cancel`, { method: 'POST' });
  } catch (e) {
    say(problemText(e));
  }
}

// ---- the run list ---------------------------------------------------------------

function runsPage() {
  const abort = new AbortController();
  const runs = new Map(); // id -> run JSON
  let order = [];
  let next = null;
  const filters = { state: '', kind: '' };
  const tbody = h('tbody');
  const live = h('span', { class: 'live muted', id: 'live' }, 'connecting…');
  const more = h('button', { type: 'button', hidden: true }, 'Older runs');
  const empty = h('p', { class: 'muted', hidden: true }, 'No runs yet. ', h('a', { href: '#/new' }, 'Submit one.'));
  const sel = (name, values) => {
    const s = h('select', { 'aria-label': name }, h('option', { value: '' }, `any ${name}`), ...values.map((v) => h('option', { value: v }, v)));
    s.addEventListener('change', () => {
      filters[name] = s.value;
      load();
    });
    return s;
  };
  fill(view, 
    h('section', { class: 'runs' },
      h('div', { class: 'toolbar' }, h('h1', {}, 'Runs'), sel('state', ['queued', 'running', 'succeeded', 'failed', 'canceled']),
        sel('kind', serverKinds()), live, h('a', { class: 'button', href: '#/new' }, 'New run')),
      h('table', { class: 'runs-table', id: 'runs' },
        h('thead', {}, h('tr', {}, ...['Run', 'Kind', 'State', 'Progress', 'Owner', 'Started', 'Duration', ''].map((t) => h('th', {}, t)))),
        tbody),
      empty, more),
  );

  function row(r) {
    const actions = h('td', { class: 'actions' });
    if (!FINAL.has(r.state)) actions.append(h('button', { type: 'button', class: 'cancel', onclick: () => cancelRun(r.id) }, 'Cancel'));
    return h('tr', { 'data-id': r.id, 'data-state': r.state },
      h('td', {}, h('a', { href: `#/runs/${r.id}` }, r.name || r.id), r.name ? h('div', { class: 'muted id' }, r.id) : null),
      h('td', {}, r.kind),
      h('td', {}, stateBadge(r.state), queueNote(r), r.error ? h('div', { class: 'error small', title: r.error }, r.error.slice(0, 80)) : null),
      h('td', {}, progressBar(r.progress, r.state)),
      h('td', {}, r.owner),
      h('td', { title: r.created_at ? `submitted ${when(r.created_at)}` : '' }, when(r.started_at) || h('span', { class: 'muted' }, 'not yet')),
      h('td', { class: 'duration' }, runDuration(r)),
      actions);
  }
  function render() {
    fill(tbody, ...order.map((id) => row(runs.get(id))));
    empty.hidden = order.length > 0;
    more.hidden = !next;
  }
  function q(extra = {}) {
    const p = new URLSearchParams({ limit: '50', ...extra });
    if (filters.state) p.set('state', filters.state);
    if (filters.kind) p.set('kind', filters.kind);
    return p;
  }
  let loading = null;
  async function load() {
    if (loading) return loading;
    loading = (async () => {
      try {
        const out = await getJson(`/runs?${q()}`, { signal: abort.signal });
        runs.clear();
        out.runs.forEach((r) => runs.set(r.id, r));
        order = out.runs.map((r) => r.id);
        next = out.next_page_token;
        render();
      } catch (e) {
        if (!abort.signal.aborted) say(problemText(e));
      } finally {
        loading = null;
      }
    })();
    return loading;
  }
  more.addEventListener('click', async () => {
    const out = await getJson(`/runs?${q({ page_token: next })}`);
    out.runs.forEach((r) => {
      runs.set(r.id, r);
      order.push(r.id);
    });
    next = out.next_page_token;
    render();
  });
  async function refreshOne(id) {
    try {
      const r = await getJson(`/runs/${id}`, { signal: abort.signal });
      runs.set(id, r);
      const tr = tbody.querySelector(`tr[data-id="${id}"]`);
      if (tr) tr.replaceWith(row(r));
    } catch {
      load();
    }
  }
  let reloadTimer = null;
  stream('/events', (event, data) => {
    if (event === 'ready') return void load();
    if (!data?.id) return;
    if (!runs.has(data.id)) {
      clearTimeout(reloadTimer);
      reloadTimer = setTimeout(load, 200); // a new run (or one on no page shown yet)
      return;
    }
    const r = runs.get(data.id);
    if (event === 'progress') {
      r.progress = data.fraction ?? r.progress;
      const cell = tbody.querySelector(`tr[data-id="${data.id}"] .progress`);
      cell?.replaceWith(progressBar(r.progress, r.state));
    } else if (event === 'state') {
      refreshOne(data.id); // timestamps, error, summary
    }
  }, { signal: abort.signal, onState: (s) => { live.textContent = s === 'live' ? '● live' : s; live.className = `live ${s}`; } });
  const tick = setInterval(() => {
    for (const tr of tbody.querySelectorAll('tr[data-state="running"]')) {
      const r = runs.get(tr.dataset.id);
      if (r) tr.querySelector('.duration').textContent = runDuration(r);
    }
  }, 1000);
  return { dispose: () => { abort.abort(); clearInterval(tick); clearTimeout(reloadTimer); } };
}

// ---- one run ---------------------------------------------------------------------

// The summary with its units (schemas/quantities.json): what the run measured
// first, then what was run, and the internals (time step, neighbour lists, speed)
// folded away; each group in the contract's order (a field the contract does not
// know goes last among the results). A nested summary (an oedometer's inline
// deposition) is one table of its own, results first.
function summaryTable(summary, q) {
  if (!summary || typeof summary !== 'object') return h('p', { class: 'muted' }, 'No summary yet (written when the run ends).');
  const order = new Map(Object.keys(q?.summary || {}).map((k, i) => [k, i]));
  const rank = (k) => (order.has(k) ? order.get(k) : 1e9);
  const sorted = (entries) => entries.sort(([a], [b]) => rank(a) - rank(b) || a.localeCompare(b));
  const value = (v) => {
    if (v === null) return h('span', { class: 'muted' }, 'n/a');
    if (Array.isArray(v)) return v.length <= 24 ? `[${v.map((x) => (Array.isArray(x) ? `[${x.map((y) => fmt(y, 6)).join(', ')}]` : fmt(x, 6))).join(', ')}]` : `[${v.length} values]`;
    if (v && typeof v === 'object') {
      // wall_forces: {wall: [fx, fy, fz]}; an inline deposition's summary: a table.
      if (Object.values(v).every((x) => Array.isArray(x))) return Object.entries(v).map(([k, x]) => `${k}: ${value(x)}`).join('; ');
      return table(sorted(Object.entries(v)).sort(([a], [b]) => groupRank(a) - groupRank(b)), 'kv nested');
    }
    if (typeof v === 'boolean') return v ? 'yes' : 'no';
    return fmt(v, 6);
  };
  const groupOf = (k) => summaryQuantity(q, k)?.group || 'result';
  const groupRank = (k) => ({ result: 0, run: 1, internal: 2 })[groupOf(k)];
  const row = ([k, v]) => {
    const e = summaryQuantity(q, k);
    return h('tr', { 'data-key': k, title: e?.description || '' },
      h('th', {}, k), h('td', { class: 'value' }, value(v)), h('td', { class: 'unit' }, e?.unit || ''));
  };
  function table(entries, cls, id) {
    return h('table', { class: cls, id }, h('tbody', {}, ...entries.map(row)));
  }
  const groups = { result: [], run: [], internal: [] };
  for (const entry of Object.entries(summary)) groups[groupOf(entry[0])].push(entry);
  return h('div', { class: 'summary-groups' },
    table(sorted(groups.result), 'kv', 'summary'),
    groups.run.length ? h('details', { class: 'summary-run', open: '' }, h('summary', {}, 'What was run'), table(sorted(groups.run), 'kv', 'summary-run')) : null,
    groups.internal.length ? h('details', { class: 'summary-internal' }, h('summary', {}, `Internals (${groups.internal.length}: time step, neighbour lists, speed)`), table(sorted(groups.internal), 'kv', 'summary-internal')) : null);
}

function runPage(id) {
  const abort = new AbortController();
  let run = null;
  let plots = null;
  const head = h('div', { class: 'run-head' });
  const links = h('div', { class: 'links' });
  const summaryBox = h('div', { class: 'summary' });
  const plotBox = h('div', { class: 'plots', id: 'plots' });
  const logBox = h('pre', { class: 'log', id: 'log-tail' });
  const specBox = h('pre', { class: 'spec', id: 'spec' });
  const snapBox = h('div', { class: 'snapshots' });
  // Results first: the summary (with units) and the plots; the log and the spec after.
  fill(view, 
    h('section', { class: 'run', 'data-id': id }, head, links,
      h('h2', {}, 'Results'), summaryBox, snapBox,
      h('h2', {}, 'History'), plotBox,
      h('details', { class: 'log-box', open: '' }, h('summary', {}, 'Log ', h('span', { class: 'muted small' }, '(last 40 lines)')), logBox),
      h('details', { class: 'spec-box' }, h('summary', {}, 'Spec (with every default applied)'), specBox)));
  let quantities = null;
  let runKinds = null;

  function renderHead() {
    const actions = [];
    if (!FINAL.has(run.state)) actions.push(h('button', { type: 'button', class: 'cancel', onclick: () => cancelRun(id) }, 'Cancel'));
    else
      actions.push(h('button', { type: 'button', onclick: async () => {
        if (!confirm(`Delete run ${id} and its files?`)) return;
        try {
          await request(`/runs/${id}`, { method: 'DELETE' });
          location.hash = '#/';
        } catch (e) { say(problemText(e)); }
      } }, 'Delete'));
    actions.push(h('button', { type: 'button', onclick: () => {
      editAsNewRun(run.spec);
    } }, 'Edit and resubmit'));
    fill(head, 
      h('h1', {}, run.name || run.id, ' ', stateBadge(run.state)),
      h('div', { class: 'meta' },
        progressBar(run.progress, run.state),
        h('span', {}, `${run.kind} · owner ${run.owner} · submitted ${when(run.created_at)}`),
        run.slurm_job_id && run.state !== 'queued' ? h('span', {}, ` · Slurm job ${run.slurm_job_id}`) : null,
        run.started_at ? h('span', {}, ` · started ${when(run.started_at)} · ${runDuration(run)}`) : null,
        run.progress_detail?.eta_seconds > 0 && !FINAL.has(run.state) ? h('span', {}, ` · about ${duration(run.progress_detail.eta_seconds)} left`) : null,
        h('span', { class: 'live muted', id: 'live' })),
      queueNote(run),
      run.error ? h('p', { class: 'error', id: 'run-error' }, run.error) : null,
      h('div', { class: 'actions' }, ...actions));
    const l = (text, path, file) => {
      const a = h('a', { class: 'button' }, text);
      downloadLink(a, path, file);
      return a;
    };
    fill(links, 
      l('history.csv', `/runs/${id}/history?format=csv`, `${id}-history.csv`),
      l('history.json', `/runs/${id}/history`, `${id}-history.json`),
      l('log', `/runs/${id}/log`, `${id}.log`),
      run.state === 'succeeded' ? l('result.h5', `/runs/${id}/result.h5`, `${id}.h5`) : h('span', { class: 'muted' }, 'result.h5 when it succeeds'),
      // A server that writes result.xdmf links it (it names <id>.h5: save both in one folder).
      run.state === 'succeeded' && run.links?.xdmf ? l('result.xdmf', run.links.xdmf, `${id}.xdmf`) : null,
      run.state === 'succeeded' ? h('a', { class: 'button primary', href: `#/runs/${id}/3d`, id: 'open-3d' }, '3-D view') : null,
      run.sample_run ? h('a', { href: `#/runs/${run.sample_run}` }, 'its sample') : null,
      run.campaign ? h('a', { href: `#/campaigns/${run.campaign.id}`, id: 'its-campaign' }, 'its campaign') : null);
    fill(summaryBox, summaryTable(run.summary, quantities));
    specBox.textContent = JSON.stringify(run.spec, null, 2);
  }

  let historyBusy = false;
  let historyAgain = false;
  async function refreshHistory() {
    if (historyBusy) {
      historyAgain = true;
      return;
    }
    historyBusy = true;
    try {
      do {
        historyAgain = false;
        // The run's columns once it has a row, before that its kind's (the engine's table).
        const have = run.history_columns?.length ? run.history_columns : kindColumns(runKinds, run.kind);
        const want = plots.columns(have);
        const p = want.length ? `?columns=${want.join(',')}` : '';
        const hist = await getJson(`/runs/${id}/history${p}`, { signal: abort.signal });
        plots.update(hist, run);
        plotBox.dataset.rows = String(hist.rows.length);
      } while (historyAgain && !abort.signal.aborted);
    } catch (e) {
      if (!abort.signal.aborted) plotBox.dataset.error = problemText(e);
    } finally {
      historyBusy = false;
    }
  }
  async function refreshLog() {
    try {
      const text = await getText(`/runs/${id}/log`, { signal: abort.signal });
      const lines = text.split('\n');
      logBox.textContent = lines.slice(-41).join('\n') || '(empty)';
      logBox.scrollTop = logBox.scrollHeight;
    } catch { /* the page shows the rest */ }
  }
  async function refreshSnapshots() {
    if (run.state !== 'succeeded') return fill(snapBox, );
    try {
      const s = await getJson(`/runs/${id}/snapshots`, { signal: abort.signal });
      fill(snapBox, h('h3', {}, `Snapshots (${s.snapshots.length})`),
        h('p', { class: 'snap-links' }, ...s.snapshots.map((x) => h('a', { href: `#/runs/${id}/3d/${x.index}`, title: `t = ${fmt(x.time)} s, step ${x.step}` }, String(x.index)))));
    } catch { fill(snapBox, ); }
  }
  async function refreshRun() {
    run = await getJson(`/runs/${id}`, { signal: abort.signal });
    renderHead();
  }

  // Live: progress refreshes the bar at once and the history and log at most every
  // 1.5 s, or 4 x the last refresh's time when that is longer (a long history is
  // read whole each time); a final state refreshes everything once more and ends
  // the stream.
  let lastLive = 0;
  let lastCost = 0;
  let liveTimer = null;
  function liveRefresh() {
    const wait = Math.max(0, Math.max(1500, 4 * lastCost) - (Date.now() - lastLive));
    if (liveTimer) return;
    liveTimer = setTimeout(async () => {
      liveTimer = null;
      lastLive = Date.now();
      await refreshRun().catch(() => {});
      await Promise.all([refreshHistory(), refreshLog()]);
      lastCost = Date.now() - lastLive;
    }, wait);
  }
  (async () => {
    try {
      [quantities, runKinds] = await Promise.all([loadQuantities(), loadRunKinds()]);
      await refreshRun();
    } catch (e) {
      fill(head, h('h1', {}, id), h('p', { class: 'error' }, problemText(e)));
      return;
    }
    plots = new RunPlots(plotBox, run, quantities);
    await Promise.all([refreshHistory(), refreshLog(), refreshSnapshots()]);
    if (FINAL.has(run.state)) return;
    stream(`/runs/${id}/events`, (event, data) => {
      if (event === 'progress') {
        run.progress = data.fraction ?? run.progress;
        run.progress_detail = data;
        head.querySelector('.progress')?.replaceWith(progressBar(run.progress, run.state));
        liveRefresh();
      } else if (event === 'state') {
        if (FINAL.has(data.state)) {
          (async () => {
            await refreshRun().catch(() => {});
            await Promise.all([refreshHistory(), refreshLog(), refreshSnapshots()]);
          })();
          return 'stop';
        }
        liveRefresh();
      }
    }, { signal: abort.signal, onState: (s) => { const l = head.querySelector('#live'); if (l) l.textContent = s === 'live' ? '● live' : s; } });
  })();
  return { dispose: () => { abort.abort(); clearTimeout(liveTimer); plots?.destroy(); } };
}

// ---- 3-D view --------------------------------------------------------------------

function view3dPage(id, snapshot) {
  let v = null;
  let disposed = false;
  const host = h('div', { class: 'view3d', id: 'view3d-host' }, h('p', { class: 'muted' }, 'Loading the shapes and the snapshot…'));
  fill(view, h('section', {},
    h('div', { class: 'toolbar' }, h('h1', {}, '3-D view'), h('a', { href: `#/runs/${id}`, id: 'back-to-run' }, `← run ${id}`)), host));
  (async () => {
    try {
      const run = await getJson(`/runs/${id}`);
      const { SnapshotView } = await import('./view3d.js'); // three.js only on this page
      if (disposed) return;
      view.querySelector('h1').textContent = `3-D view · ${run.name || run.id}`;
      v = new SnapshotView(host, run);
      await v.start(snapshot);
    } catch (e) {
      fill(host, h('p', { class: 'error' }, problemText(e)));
    }
  })();
  return { dispose: () => { disposed = true; v?.dispose(); } };
}

loadServiceInfo().then(route);
