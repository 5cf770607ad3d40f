// End-to-end tests of dem-server's web page in headless Chromium (Debian's
// /usr/bin/chromium driven by playwright-core). Each test starts its own dem-server
// on --port 0 with a fresh data folder, and blocks every request that does not go to
// it: the page must work without a network. Screenshots go to --shots.
//
//   node tests/web/e2e.mjs --server build/bin/dem-server --modules build/web-e2e/node_modules
//        --shots build/web-screenshots [--chromium /usr/bin/chromium] [--test-name-pattern RE]
//
// Exit 77 (ctest SKIP_RETURN_CODE) when Chromium or playwright-core is missing.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';

import { LONG, openPage, quickRadial, shot, slowRadial, startServer, tinyDeposition, tinyOedometer } from './harness.mjs';

// ---- the tests ----------------------------------------------------------------------

test('run list shows a submitted run and its progress changing, and cancels', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    const t0 = Date.now();
    await page.goto(srv.base + '/');
    await page.waitForSelector('#runs');
    await page.waitForSelector('#live.live:has-text("live")');
    console.log(`run list: shown and live ${Date.now() - t0} ms after navigation`);
    // Submitted by another client: the list learns of it over /events, no reload.
    const sub = await srv.api('/runs', { method: 'POST', body: slowRadial });
    assert.equal(sub.status, 201, sub.text);
    const id = sub.json.id;
    const row = page.locator(`tr[data-id="${id}"]`);
    await row.waitFor();
    assert.match(await row.textContent(), /slow radial/);
    assert.match(await row.locator('td').nth(1).textContent(), /radial/);
    assert.match(await row.locator('td').nth(4).textContent(), /local/);
    const seen = new Set();
    const end = Date.now() + LONG;
    while (Date.now() < end) {
      const p = await row.locator('.progress').getAttribute('data-progress').catch(() => null);
      if (p !== null) seen.add(p);
      const state = await row.getAttribute('data-state').catch(() => null);
      if (state === 'succeeded' && seen.size >= 2) break;
      if (state === 'failed' || state === 'canceled') break;
      await page.waitForTimeout(100);
    }
    const values = [...seen].map(Number).sort((a, b) => a - b);
    console.log(`progress values seen in the list: ${values.join(', ')}`);
    assert.ok(values.length >= 2, `at least two progress values (saw ${values})`);
    assert.ok(values.some((v) => v > 0 && v < 1), `a value strictly between 0 and 1 (saw ${values})`);
    await page.waitForSelector(`tr[data-id="${id}"][data-state="succeeded"]`);
    assert.notEqual((await row.locator('td.duration').textContent()).trim(), '', 'a duration');
    assert.match(await row.locator('td').nth(5).textContent(), /\d{4}-\d\d-\d\d/, 'a start time');
    await shot(page, 'runs');
    // Cancel from the list.
    const slow = await srv.api('/runs', { method: 'POST', body: { kind: 'radial', name: 'to be canceled', threads: 1, radial: { plate_velocity: 0.0005 } } });
    const crow = page.locator(`tr[data-id="${slow.json.id}"]`);
    await crow.locator('button.cancel').click();
    await page.waitForSelector(`tr[data-id="${slow.json.id}"][data-state="canceled"]`);
    assert.equal((await srv.api(`/runs/${slow.json.id}`)).json.state, 'canceled');
  } finally {
    await close().finally(srv.stop);
  }
});

test('form submits a valid spec and shows the pointer of an invalid one next to its field', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    await page.goto(srv.base + '/#/new/radial');
    const field = (ptr) => page.locator(`.field[data-pointer="${ptr}"]`);
    await field('/radial/plate_velocity').waitFor();
    // Defaults shown: as placeholder and in the help.
    assert.equal(await field('/radial/plate_velocity').locator('input').getAttribute('placeholder'), '0.01');
    assert.match(await field('/radial/plate_velocity').locator('.help').textContent(), /default: 0\.01/);
    assert.equal(await field('/contact/kn').locator('input').getAttribute('placeholder'), '5500000');
    // Valid: a quick radial run.
    await field('/name').locator('input').fill('from the form');
    await field('/radial/plate_velocity').locator('input').fill('0.2');
    await field('/radial/max_displacement').locator('input').fill('6e-4');
    assert.deepEqual(JSON.parse(await page.locator('#spec-preview').textContent()),
      { kind: 'radial', name: 'from the form', radial: { plate_velocity: 0.2, max_displacement: 6e-4 } });
    await page.click('#submit-run');
    await page.waitForURL(/#\/runs\/[^/]+$/);
    const id = decodeURIComponent(page.url().split('#/runs/')[1]);
    const run = (await srv.api(`/runs/${id}`)).json;
    assert.equal(run.name, 'from the form');
    assert.equal(run.spec.radial.plate_velocity, 0.2);
    // Invalid: two bad fields, each message next to its own field.
    await page.goto(srv.base + '/#/new/radial');
    await field('/contact/kn').waitFor({ state: 'attached' });
    await page.locator('details[data-pointer="/contact"] > summary').click();
    await field('/contact/kn').locator('input').fill('-5.5e6');
    await field('/radial/plate_velocity').locator('input').fill('fast');
    await page.click('#submit-run');
    const err = field('/contact/kn').locator('.field-error');
    await err.filter({ hasText: /\S/ }).waitFor();
    assert.match(await err.textContent(), /must be > 0/);
    assert.equal(await field('/contact/kn').locator('input').getAttribute('aria-invalid'), 'true');
    assert.match(await field('/radial/plate_velocity').locator('.field-error').textContent(), /number/);
    assert.equal((await field('/radial/max_displacement').locator('.field-error').textContent()).trim(), '');
    assert.match(await page.locator('#form-problems').textContent(), /422/);
    assert.ok(page.url().endsWith('#/new/radial'), 'stays on the form');
    await shot(page, 'form-invalid');
    // The raw JSON editor: a key the schema does not have is reported by pointer.
    await page.check('#raw-toggle');
    await page.fill('#raw-spec', JSON.stringify({ kind: 'radial', radial: { plate_speed: 1 } }));
    await page.click('#submit-run');
    await page.locator('#form-problems .unmatched, #form-problems').filter({ hasText: '/radial' }).first().waitFor();
    assert.equal((await srv.api('/runs')).json.runs.length, 1, 'only the valid spec made a run');
  } finally {
    await close().finally(srv.stop);
  }
});

test('run pages draw their plots with one point per history row', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    // A radial run, watched live from its start (a slower plate: ~10 s).
    const sub = await srv.api('/runs', { method: 'POST', body: { ...slowRadial, radial: { plate_velocity: 0.002, max_displacement: 0.00025 } } });
    const id = sub.json.id;
    await page.goto(`${srv.base}/#/runs/${id}`);
    const fig = page.locator('figure[data-plot="force-displacement"]');
    await fig.waitFor();
    const counts = new Set();
    const watchStart = Date.now();
    for (;;) {
      const state = (await srv.api(`/runs/${id}`)).json.state;
      if (state === 'failed') throw new Error('the radial run failed');
      if (state === 'succeeded') break;
      counts.add(Number(await fig.getAttribute('data-points')));
      await page.waitForTimeout(200);
    }
    const watched = Date.now() - watchStart;
    console.log(`radial plot point counts seen while running (${watched} ms): ${[...counts].join(', ')}`);
    const rows = (await srv.api(`/runs/${id}/history`)).json.rows.length;
    assert.ok(rows > 10, `history rows: ${rows}`);
    // Live: watched for long enough, the plot grew while the run went on (the page
    // refreshes at most every 1.5 s).
    if (watched > 5000) assert.ok([...counts].some((n) => n > 0 && n < rows), `live point counts ${[...counts]} of ${rows}`);
    await page.waitForSelector(`figure[data-plot="force-displacement"][data-points="${rows}"]`);
    const plotted = await fig.evaluate((el) => el.uplot.data.map((s) => s.length));
    assert.deepEqual(plotted, plotted.map(() => rows), 'every series has one value per row');
    await page.waitForSelector('#summary');
    assert.match(await page.locator('#summary').textContent(), /peak_force/);
    assert.match(await page.locator('#log-tail').textContent(), /\S/);
    for (const name of ['history.csv', 'history.json', 'log', 'result.h5'])
      assert.equal(await page.locator('.links a', { hasText: name }).count(), 1, name);
    await shot(page, 'run-radial');

    // An oedometer (deposited inline): stress, broken fraction with the rate-2 line,
    // e and e* with Eq. 3.3's e*.
    const oed = (await srv.api('/runs', { method: 'POST', body: tinyOedometer })).json;
    const done = await srv.waitState(oed.id, ['succeeded', 'failed'], undefined, 240_000);
    assert.equal(done.state, 'succeeded', done.error);
    const orows = (await srv.api(`/runs/${oed.id}/history`)).json.rows.length;
    const t0 = Date.now();
    await page.goto(`${srv.base}/#/runs/${oed.id}`);
    await page.waitForSelector(`figure[data-plot="void-ratios"][data-points="${orows}"]`);
    console.log(`oedometer run page: 3 plots of ${orows} rows drawn ${Date.now() - t0} ms after navigation`);
    for (const [plot, series] of [['stress-strain', 1], ['broken-fraction', 2], ['void-ratios', 4]]) {
      const f = page.locator(`figure[data-plot="${plot}"][data-points="${orows}"]`);
      await f.waitFor();
      const lens = await f.evaluate((el) => el.uplot.data.map((s) => s.length));
      assert.equal(lens.length, series + 1, `${plot}: x and ${series} series`);
      assert.ok(lens.every((n) => n === orows), `${plot}: ${lens} vs ${orows} rows`);
    }
    assert.match(await page.locator('figure[data-plot="broken-fraction"]').textContent(), /rate 2/);
    assert.match(await page.locator('figure[data-plot="void-ratios"]').textContent(), /Eq\. 3\.3/);
    // The Eq. 3.3 series is e* of the simulated e: check one value.
    const check = await page.locator('figure[data-plot="void-ratios"]').evaluate((el) => {
      const d = el.uplot.data;
      const i = d[0].length - 1;
      return { eps: d[0][i], e: d[1][i], model: d[3][i] };
    });
    const E0 = done.summary?.E0 ?? 0.0061 ** 2 / (0.0085 ** 2 - 0.0061 ** 2);
    const k = (1 - Math.min(1, 2 * check.eps)) * E0;
    assert.ok(Math.abs(check.model - (check.e - k) / (1 + k)) < 1e-9, JSON.stringify(check));
    await shot(page, 'run-oedometer');
  } finally {
    await close().finally(srv.stop);
  }
});

test('3-D view renders a snapshot into a non-empty canvas', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    const dep = (await srv.api('/runs', { method: 'POST', body: tinyDeposition })).json;
    const done = await srv.waitState(dep.id, ['succeeded', 'failed'], undefined, 240_000);
    assert.equal(done.state, 'succeeded', done.error);
    const list = (await srv.api(`/runs/${dep.id}/snapshots`)).json.snapshots;
    assert.ok(list.length >= 2, `snapshots: ${JSON.stringify(list)}`);
    await page.goto(`${srv.base}/#/runs/${dep.id}`);
    // The deposition's own plots first: kinetic energy and packing height vs time.
    const drows = (await srv.api(`/runs/${dep.id}/history`)).json.rows.length;
    for (const plot of ['kinetic-energy', 'packing-height'])
      await page.waitForSelector(`figure[data-plot="${plot}"][data-points="${drows}"]`);
    await shot(page, 'run-deposition');
    await page.click('#open-3d');
    const t0 = Date.now();
    await page.waitForSelector('canvas#view3d[data-snapshot="final"]');
    console.log(`3-D view: final snapshot drawn ${Date.now() - t0} ms after the click`);
    assert.equal(await page.getAttribute('canvas#view3d', 'data-bodies'), String(4 * 12));
    // Pixels: read back the WebGL canvas (preserveDrawingBuffer) and count those
    // that are not the background, and the colours among them (one per cluster).
    const pixels = () => page.evaluate(() => {
      const gl = document.getElementById('view3d');
      const c = document.createElement('canvas');
      c.width = gl.width;
      c.height = gl.height;
      const ctx = c.getContext('2d');
      ctx.drawImage(gl, 0, 0);
      const px = ctx.getImageData(0, 0, c.width, c.height).data;
      let fg = 0;
      const hues = new Set();
      for (let i = 0; i < px.length; i += 4) {
        const [r, g, b] = [px[i], px[i + 1], px[i + 2]];
        if (Math.abs(r - 0xf4) + Math.abs(g - 0xf6) + Math.abs(b - 0xf8) < 24) continue;
        fg++;
        const mx = Math.max(r, g, b), mn = Math.min(r, g, b);
        if (mx - mn > 40) {
          let hh = mx === r ? (g - b) / (mx - mn) : mx === g ? 2 + (b - r) / (mx - mn) : 4 + (r - g) / (mx - mn);
          hues.add(Math.round(((hh * 60 + 360) % 360) / 20));
        }
      }
      return { fg, total: px.length / 4, hues: hues.size };
    });
    const fin = await pixels();
    console.log(`3-D view, final: ${fin.fg} of ${fin.total} pixels drawn, ${fin.hues} hue bins`);
    assert.ok(fin.fg > 0.01 * fin.total, `non-background pixels: ${fin.fg} of ${fin.total}`);
    assert.ok(fin.hues >= 3, `clusters in several colours (hue bins: ${fin.hues})`);
    // The walls (issue 17): bottom plate, mould and top plate, as the engine drew them.
    const snapFinal = (await srv.api(`/runs/${dep.id}/snapshots/final`)).json;
    assert.deepEqual(snapFinal.walls.names, ['bottom', 'mould', 'top']);
    assert.deepEqual(snapFinal.walls.kind, ['plane', 'cylinder', 'plane']);
    assert.equal(snapFinal.walls.points.length, 3 * snapFinal.walls.point_wall.length);
    await page.waitForSelector('canvas#view3d[data-walls="3"]');
    const withWalls = await pixels();
    await page.uncheck('#show-walls');
    await page.waitForSelector('canvas#view3d[data-walls="0"]');
    const noWalls = await pixels();
    console.log(`3-D view: ${withWalls.fg} pixels drawn with the walls, ${noWalls.fg} without`);
    assert.ok(withWalls.fg > noWalls.fg, `the walls add pixels (${withWalls.fg} vs ${noWalls.fg})`);
    await page.check('#show-walls');
    await page.waitForSelector('canvas#view3d[data-walls="3"]');
    await shot(page, 'view3d');
    // Another snapshot from the slider, and the intact/broken colouring.
    await page.locator('#snapshot-slider').fill('0');
    await page.waitForSelector(`canvas#view3d[data-snapshot="${list[0].index}"]`);
    const first = await pixels();
    assert.ok(first.fg > 0.005 * first.total, `snapshot 0: ${first.fg} pixels`);
    await page.selectOption('#colour-mode', 'broken');
    const intact = await pixels();
    assert.ok(intact.hues <= 2, `one colour for intact clusters (hue bins ${intact.hues})`);
  } finally {
    await close().finally(srv.stop);
  }
});

test('with tokens the page asks for one, keeps it in the tab and lists only its runs', async () => {
  const srv = await startServer({ tokens: ['ann', 'bob'] });
  const { page, close } = await openPage(srv.base);
  try {
    const mine = (await srv.api('/runs', { method: 'POST', body: quickRadial, token: srv.tokens.ann })).json;
    const theirs = (await srv.api('/runs', { method: 'POST', body: { ...quickRadial, name: 'bob run' }, token: srv.tokens.bob })).json;
    await page.goto(srv.base + '/');
    await page.waitForSelector('#banner:not([hidden])');
    assert.match(await page.textContent('#banner'), /token/i);
    await page.fill('#token', srv.tokens.ann);
    await page.click('#token-form button');
    await page.waitForSelector(`tr[data-id="${mine.id}"]`);
    assert.equal(await page.locator(`tr[data-id="${theirs.id}"]`).count(), 0, "bob's run is not listed");
    assert.match(await page.textContent('#whoami'), /ann/);
    assert.equal(await page.evaluate(() => sessionStorage.getItem('tube-dem.token')), srv.tokens.ann);
    // Still there after a reload (the same tab), and live: ann's new run appears.
    await page.reload();
    await page.waitForSelector(`tr[data-id="${mine.id}"]`);
    await page.waitForSelector('#live.live:has-text("live")');
    const next = (await srv.api('/runs', { method: 'POST', body: { ...quickRadial, name: 'second' }, token: srv.tokens.ann })).json;
    await page.waitForSelector(`tr[data-id="${next.id}"]`);
    // The run page and its downloads work with the token too.
    await srv.waitState(mine.id, ['succeeded'], srv.tokens.ann);
    await page.goto(`${srv.base}/#/runs/${mine.id}`);
    await page.waitForSelector('figure[data-plot="force-displacement"][data-points]');
    const download = page.waitForEvent('download');
    await page.locator('.links a', { hasText: 'history.csv' }).click();
    const file = await (await download).path();
    assert.match(fs.readFileSync(file, 'utf8'), /^step \[-\],time \[s\],/);
    await shot(page, 'tokens-run');
  } finally {
    await close().finally(srv.stop);
  }
});

test('campaign page draws error bars, one point per parameter value, and the members\' curves with their band', async () => {
  const srv = await startServer({ args: ['--workers', '2', '--max-threads', '1'] });
  const { page, close } = await openPage(srv.base);
  try {
    // Three frictions x two seeds of two-shell depositions (about a second each).
    const base = { kind: 'deposition', threads: 1, output: { history_every: 0.001 },
      deposition: { clusters: 2, mould_diameter: 0.04, initial_speed: 0.0, max_time: 0.2, orientations: 'random', rest_kinetic_energy: 1e-2, rest_time: 0.01 } };
    const sub = await srv.api('/campaigns', { method: 'POST', body: { name: 'web sweep', base, vary: [{ pointer: '/deposition/friction', values: [0.3, 0.05, 0.15] }], seeds: 2 } });
    assert.equal(sub.status, 201, sub.text);
    const id = sub.json.id;
    const end = Date.now() + 240_000;
    let k;
    while (Date.now() < end) {
      k = (await srv.api(`/campaigns/${id}`)).json;
      if (k.finished === k.members_total) break;
      await new Promise((r) => setTimeout(r, 200));
    }
    assert.equal(k.state, 'succeeded', JSON.stringify(k.counts));
    const stats = (await srv.api(`/campaigns/${id}/stats`)).json;

    await page.goto(`${srv.base}/#/campaigns`);
    const row = page.locator(`#campaigns tr[data-id="${id}"]`);
    await row.waitFor();
    assert.match(await row.textContent(), /web sweep/);
    assert.match(await row.textContent(), /6\/6/);
    await row.locator('a').first().click();
    await page.waitForURL(new RegExp(`#/campaigns/${id}$`));

    // n against friction: one point per friction value, sorted, at the stats' means,
    // and an error bar (mean +- sd) drawn at each.
    const fig = page.locator('figure[data-plot="campaign-field"][data-errorbars="3"]');
    await fig.waitFor();
    assert.equal(await fig.getAttribute('data-points'), '3');
    const plotted = await fig.evaluate((el) => ({ x: el.uplot.data[0], mean: el.uplot.data[1], sd: el.bars.sds[0] }));
    assert.deepEqual(plotted.x, [0.05, 0.15, 0.3]);
    for (let i = 0; i < 3; i++) {
      const g = stats.groups.find((x) => x.point['/deposition/friction'] === plotted.x[i]);
      assert.equal(plotted.mean[i], g.fields.number_density.mean);
      assert.equal(plotted.sd[i], g.fields.number_density.std);
    }
    // The bars are on the canvas: pixels of the series colour along each bar, away from its marker.
    const inked = await fig.evaluate((el) => {
      const u = el.uplot;
      const ctx = u.ctx;
      return el.uplot.data[0].map((x, i) => {
        const m = u.data[1][i], sd = el.bars.sds[0][i];
        const px = Math.round(u.valToPos(x, 'x', true));
        const top = u.valToPos(m + sd, 'y', true), mid = u.valToPos(m, 'y', true);
        if (Math.abs(mid - top) < 10) return 'short';
        const py = Math.round(top + (mid - top) * 0.25);
        const d = ctx.getImageData(px - 1, py, 3, 1).data;
        let ink = 0;
        for (let j = 0; j < d.length; j += 4) if (d[j + 3] > 0 && d[j] + d[j + 1] + d[j + 2] < 600) ink++;
        return ink > 0 ? 'inked' : `blank at ${px},${py}`;
      });
    });
    console.log(`campaign field plot, error bar pixels: ${inked.join(', ')}`);
    assert.ok(inked.every((v) => v !== 'blank' && !v.startsWith('blank')), inked.join(', '));
    assert.ok(inked.includes('inked'), 'at least one bar long enough to test');

    // The members' curves, each point's mean and band, on one plot.
    const curves = page.locator('figure[data-plot="campaign-curves"][data-members="6"]');
    await curves.waitFor();
    assert.equal(await curves.getAttribute('data-groups'), '3');
    const shape = await curves.evaluate((el) => ({ series: el.uplot.series.length, bands: el.uplot.bands?.length ?? el.uplot.opts?.bands?.length }));
    assert.equal(shape.series, 1 + 6 + 3 * 3, 'x, six members, and per point mean + sd, mean - sd, mean');

    // A link to every member's run page.
    const links = page.locator('#members a.member-link');
    assert.equal(await links.count(), 6);
    await shot(page, 'campaign');
    await links.first().click();
    await page.waitForURL(/#\/runs\/[0-9a-f]{32}$/);
    await page.waitForSelector('#its-campaign');
    assert.equal(await page.getAttribute('#its-campaign', 'href'), `#/campaigns/${id}`);
  } finally {
    await close().finally(srv.stop);
  }
});

// A download triggered on the page: its file's bytes.
async function downloaded(page, click) {
  const wait = page.waitForEvent('download');
  await click();
  const d = await wait;
  return { name: d.suggestedFilename(), bytes: fs.readFileSync(await d.path()) };
}

test('run page shows units and the engine\u2019s E0 while an oedometer runs, results first', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    // Slower than tinyOedometer: the compression takes several seconds, to be watched.
    const spec = { ...tinyOedometer, name: 'watched oedometer', oedometer: { ...tinyOedometer.oedometer, plate_velocity: 0.1, max_strain: 0.15 } };
    const oed = (await srv.api('/runs', { method: 'POST', body: spec })).json;
    await page.goto(`${srv.base}/#/runs/${oed.id}`);
    const note = page.locator('figure[data-plot="void-ratios"] .plot-note');
    await note.waitFor();
    // Before the compression starts the page says E0 is not known yet; then the
    // engine's value, from its progress records, while the run goes on.
    let liveE0 = null;
    let liveState = null;
    const end = Date.now() + 240_000;
    while (Date.now() < end) {
      const text = (await note.textContent()) || '';
      const m = /E0 = \(\u03c0 R_ext\u00b2 L \u2212 V_s\)\/V_s of the run\u2019s shells = ([0-9.]+)/.exec(text);
      const run = (await srv.api(`/runs/${oed.id}`)).json;
      if (m) {
        liveE0 = Number(m[1]);
        liveState = run.state;
        assert.ok(Math.abs(liveE0 - run.progress_detail.constants.E0) < 1e-3, `${liveE0} vs ${JSON.stringify(run.progress_detail)}`);
        break;
      }
      if (['succeeded', 'failed', 'canceled'].includes(run.state)) break;
      await page.waitForTimeout(150);
    }
    console.log(`E0 shown while ${liveState}: ${liveE0}`);
    assert.equal(liveState, 'running', 'E0 shown while the run runs');
    assert.ok(Math.abs(liveE0 - 0.0061 ** 2 / (0.0085 ** 2 - 0.0061 ** 2)) > 0.05, `not 1.062: ${liveE0}`);
    const done = await srv.waitState(oed.id, ['succeeded', 'failed'], undefined, 300_000);
    assert.equal(done.state, 'succeeded', done.error);
    assert.ok(Math.abs(liveE0 - done.summary.E0) < 1e-3, `one E0: live ${liveE0}, summary ${done.summary.E0}`);
    await page.waitForSelector(`figure[data-plot="void-ratios"][data-points="${(await srv.api(`/runs/${oed.id}/history`)).json.rows.length}"]`);
    assert.ok((await note.textContent()).includes(`= ${String(Number(done.summary.E0.toPrecision(4)))} (the engine`), await note.textContent());
    // Results first with units; what was run below; internals folded.
    await page.waitForSelector('#summary tr[data-key="final_stress"]');
    assert.equal((await page.textContent('#summary tr[data-key="final_stress"] td.unit')).trim(), 'Pa');
    assert.equal((await page.textContent('#summary tr[data-key="initial_height"] td.unit')).trim(), 'm');
    assert.equal(await page.locator('#summary tr[data-key="dt"]').count(), 0, 'dt is not among the results');
    assert.equal(await page.locator('details.summary-internal').first().getAttribute('open'), null, 'internals folded');
    assert.equal(await page.locator('#summary-internal tr[data-key="dt"] td.unit').textContent(), 's');
    const order = await page.evaluate(() => [...document.querySelectorAll('section.run h2')].map((e) => e.textContent));
    assert.deepEqual(order.slice(0, 2), ['Results', 'History']);
    // Axes say the CSV's units.
    const labels = await page.locator('figure[data-plot="stress-strain"]').evaluate((el) => el.uplot.axes.map((a) => a.label));
    assert.deepEqual(labels, ['axial strain ε_a = ln(h0/h) [-]', 'axial stress σ_a [Pa]']);
    const csv = (await srv.api(`/runs/${oed.id}/history?format=csv&columns=axial_strain,axial_stress`)).text;
    assert.equal(csv.split('\n')[0], 'axial_strain [-],axial_stress [Pa]');
    await shot(page, 'run-units');
  } finally {
    await close().finally(srv.stop);
  }
});

test('plots export as PNG and SVG', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    const run = (await srv.api('/runs', { method: 'POST', body: quickRadial })).json;
    await srv.waitState(run.id, ['succeeded']);
    const rows = (await srv.api(`/runs/${run.id}/history`)).json.rows.length;
    await page.goto(`${srv.base}/#/runs/${run.id}`);
    const fig = page.locator(`figure[data-plot="force-displacement"][data-points="${rows}"]`);
    await fig.waitFor();
    const png = await downloaded(page, () => fig.locator('button[data-format="png"]').click());
    assert.equal(png.name, `${run.id}-force-displacement.png`);
    assert.deepEqual([...png.bytes.subarray(0, 8)], [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a], 'a PNG');
    assert.ok(png.bytes.length > 5000, `PNG of ${png.bytes.length} bytes`);
    const svg = await downloaded(page, () => fig.locator('button[data-format="svg"]').click());
    assert.equal(svg.name, `${run.id}-force-displacement.svg`);
    const text = svg.bytes.toString('utf8');
    assert.match(text, /^<svg xmlns="http:\/\/www\.w3\.org\/2000\/svg"/);
    assert.match(text, /plate displacement \[m\]/);
    assert.match(text, /force \[N\]/);
    const lines = [...text.matchAll(/<polyline class="series"[^>]* points="([^"]*)"/g)].map((m) => m[1].trim().split(/\s+/).length);
    console.log(`SVG export: ${lines.length} series of ${lines.join(', ')} points (${rows} rows)`);
    assert.ok(lines.length >= 1 && lines[0] > 0.9 * rows, `series points ${lines} vs ${rows} rows`);
    // The SVG is well-formed: the browser parses it.
    const ok = await page.evaluate((t) => !new DOMParser().parseFromString(t, 'image/svg+xml').querySelector('parsererror'), text);
    assert.ok(ok, 'the SVG parses');
  } finally {
    await close().finally(srv.stop);
  }
});

test('form shows the cost estimate before submitting', async () => {
  const srv = await startServer();
  const { page, close } = await openPage(srv.base);
  try {
    // The empty oedometer form is the paper's sample 6: 203 shells x 12 sectors,
    // hours of wall time; the estimate says so before anything is sent.
    await page.goto(srv.base + '/#/new/oedometer');
    const cost = page.locator('#cost-estimate[data-bodies="2436"]');
    await cost.waitFor();
    const text = await cost.textContent();
    console.log(`cost of the default oedometer: ${text}`);
    assert.match(text, /about \d+ h \d+ min on this server · 2436 bodies/);
    assert.ok(Number(await cost.getAttribute('data-wall-seconds')) > 1800);
    assert.match(await page.textContent('#submit-run'), /Submit run \(about \d+ h/);
    // A small sample: the estimate follows the form.
    await page.locator('details[data-pointer="/oedometer/sample"] > summary').click();
    await page.locator('details[data-pointer="/oedometer/sample/deposition"] > summary').click();
    await page.locator('.field[data-pointer="/oedometer/sample/deposition/clusters"] input').fill('5');
    await page.waitForSelector('#cost-estimate[data-bodies="60"]');
    assert.equal(await page.textContent('#submit-run'), 'Submit run');
    // A slip is refused there too, before submitting.
    await page.locator('.field[data-pointer="/oedometer/sample/deposition/mould_diameter"] input').fill('50');
    await page.locator('#cost-estimate').filter({ hasText: /No estimate: the spec has 1 problem/ }).waitFor();
    await shot(page, 'form-cost');
    assert.equal((await srv.api('/runs')).json.runs.length, 0, 'a dry run queues nothing');
  } finally {
    await close().finally(srv.stop);
  }
});
