// The harness of the web page's end-to-end tests (e2e.mjs): the command line, one
// headless Chromium for the whole file (before/after), a dem-server of its own per
// test, pages that may reach nothing but that server, screenshots, and the small
// specs the tests submit. Importing it parses the options and exits 77 (ctest
// SKIP_RETURN_CODE) when Chromium or playwright-core is missing.

import { before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { parseArgs } from 'node:util';
import { execFileSync } from 'node:child_process';

const { values: opt } = parseArgs({
  options: {
    server: { type: 'string' },
    modules: { type: 'string' },
    shots: { type: 'string', default: 'web-screenshots' },
    chromium: { type: 'string', default: '/usr/bin/chromium' },
    'test-name-pattern': { type: 'string' },
  },
  strict: false,
});
if (!opt.server || !fs.existsSync(opt.server)) {
  console.error(`e2e: --server ${opt.server} is not a dem-server binary`);
  process.exit(2);
}
if (!fs.existsSync(opt.chromium)) {
  console.error(`e2e: SKIP: no Chromium at ${opt.chromium} (scripts/deps.sh installs Debian's chromium)`);
  process.exit(77);
}
let chromium;
try {
  chromium = createRequire(path.join(path.resolve(opt.modules || 'node_modules'), 'x.js'))('playwright-core').chromium;
} catch (e) {
  console.error(`e2e: SKIP: playwright-core is not installed in ${opt.modules}: ${e.message}`);
  process.exit(77);
}
fs.mkdirSync(opt.shots, { recursive: true });

export const LONG = 120_000; // generous waits: a loaded 2-core machine
let browser;

before(async () => {
  browser = await chromium.launch({
    executablePath: opt.chromium,
    headless: true,
    // SwiftShader: WebGL in software, no GPU needed.
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
});
after(async () => {
  await browser?.close();
});

// ---- a dem-server of its own per test ---------------------------------------------

export async function startServer({ tokens = [], args = [] } = {}) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'tube-web-e2e-'));
  const data = path.join(dir, 'data');
  const tok = {};
  for (const name of tokens)
    tok[name] = execFileSync(opt.server, ['token', 'add', name, '--data', data], { stdio: ['ignore', 'pipe', 'ignore'] })
      .toString().trim();
  const child = spawn(opt.server, ['--port', '0', '--data', data, '--checkpoint-every', '0', '--cancel-grace', '1', ...args], {
    stdio: ['ignore', 'ignore', 'pipe'],
  });
  let log = '';
  const port = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`dem-server did not start:\n${log}`)), 60_000);
    child.stderr.on('data', (d) => {
      log += d;
      const m = /listening on http:\/\/127\.0\.0\.1:(\d+) \(/.exec(log);
      if (m) {
        clearTimeout(timer);
        resolve(Number(m[1]));
      }
    });
    child.on('exit', (code) => reject(new Error(`dem-server exited (${code}):\n${log}`)));
  });
  const base = `http://127.0.0.1:${port}`;
  const api = async (p, { method = 'GET', body, token } = {}) => {
    const headers = { 'Content-Type': 'application/json' };
    if (token) headers.Authorization = `Bearer ${token}`;
    const res = await fetch(base + p, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    const text = await res.text();
    let json = null;
    try {
      json = JSON.parse(text);
    } catch { /* not JSON */ }
    return { status: res.status, json, text };
  };
  const waitState = async (id, states, token, ms = LONG) => {
    const end = Date.now() + ms;
    let r;
    while (Date.now() < end) {
      r = await api(`/runs/${id}`, { token });
      if (states.includes(r.json?.state)) return r.json;
      await new Promise((res) => setTimeout(res, 100));
    }
    throw new Error(`run ${id} did not reach ${states}: ${r?.text}`);
  };
  const stop = async () => {
    if (child.exitCode === null) {
      child.kill('SIGTERM');
      await new Promise((res) => child.on('exit', res));
    }
    if (!process.env.TUBE_KEEP_TEST_DIRS) fs.rmSync(dir, { recursive: true, force: true });
  };
  return { base, api, waitState, stop, tokens: tok, log: () => log };
}

// A page on `base` that may reach nothing else; page errors are collected.
export async function openPage(base) {
  const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
  const outside = [];
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith(base) || url.startsWith('data:') || url.startsWith('blob:')) return route.continue();
    outside.push(url);
    return route.abort();
  });
  const page = await context.newPage();
  page.setDefaultTimeout(LONG);
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => {
    // Answers of 4xx/5xx are logged by Chromium as "Failed to load resource": expected.
    if (m.type() === 'error' && !/Failed to load resource/.test(m.text())) errors.push(m.text());
  });
  const close = async () => {
    await context.close();
    assert.deepEqual(outside, [], 'the page asked for something outside dem-server');
    assert.deepEqual(errors, [], 'the page had errors');
  };
  return { page, close, errors };
}

export async function shot(page, name) {
  await page.screenshot({ path: path.join(opt.shots, `${name}.png`), fullPage: true });
}

// Small fast specs (tests/curl/specs, tests/server): seconds each.
export const quickRadial = { kind: 'radial', name: 'quick radial', threads: 1, radial: { plate_velocity: 0.2, max_displacement: 0.0006 } };
// ~5 s of simulation with a progress line per second: long enough to see it move.
export const slowRadial = { kind: 'radial', name: 'slow radial', threads: 1, radial: { plate_velocity: 0.005, max_displacement: 0.00025 } };
export const tinyDeposition = {
  kind: 'deposition', name: 'four shells', threads: 1,
  deposition: { clusters: 4, mould_diameter: 0.05, initial_speed: 0.0, orientations: 'random', rest_kinetic_energy: 1e-3, rest_time: 0.005, max_time: 0.6 },
  output: { history_every: 0.005, snapshot_every: 0.05 },
};
export const tinyOedometer = {
  kind: 'oedometer', name: 'five-shell oedometer', threads: 1,
  oedometer: {
    sample: { deposition: { clusters: 5, mould_diameter: 0.05, initial_speed: 0.0, orientations: 'horizontal', rest_kinetic_energy: 1e-3, rest_time: 0.005, max_time: 0.8 } },
    plate_velocity: 0.5, max_strain: 0.3,
  },
  output: { history_every: 2e-4 },
};
