// The REST API of dem-server (DESIGN.md section 6) from the browser: the token kept
// in this tab's session storage and sent as a Bearer header, problem+json errors as
// ApiError, and Server-Sent Events read with fetch() streaming (EventSource cannot
// send an Authorization header).

const TOKEN_KEY = 'tube-dem.token';

export function getToken() {
  return sessionStorage.getItem(TOKEN_KEY) || '';
}

export function setToken(t) {
  if (t) sessionStorage.setItem(TOKEN_KEY, t);
  else sessionStorage.removeItem(TOKEN_KEY);
}

function headers(extra = {}) {
  const h = { ...extra };
  const t = getToken();
  if (t) h.Authorization = `Bearer ${t}`;
  return h;
}

export class ApiError extends Error {
  constructor(status, problem) {
    super(problem?.detail || problem?.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
  }
}

async function problemOf(res) {
  const text = await res.text();
  try {
    return JSON.parse(text);
  } catch {
    return { title: res.statusText, detail: text.slice(0, 300) || res.statusText };
  }
}

// Listeners of 401 answers (the page asks for a token).
const unauthorised = new Set();
export function onUnauthorised(f) {
  unauthorised.add(f);
}

export async function request(path, { method = 'GET', body, signal, accept = 'application/json' } = {}) {
  const init = { method, signal, headers: headers({ Accept: accept }) };
  if (body !== undefined) {
    init.body = typeof body === 'string' ? body : JSON.stringify(body);
    init.headers['Content-Type'] = 'application/json';
  }
  const res = await fetch(path, init);
  if (!res.ok) {
    const p = await problemOf(res);
    if (res.status === 401) unauthorised.forEach((f) => f(p));
    throw new ApiError(res.status, p);
  }
  return res;
}

export async function getJson(path, opts) {
  const res = await request(path, opts);
  return res.status === 204 ? null : res.json();
}

export async function getText(path, opts) {
  return (await request(path, { ...opts, accept: 'text/plain' })).text();
}

// A link that downloads with the token: a plain <a href> cannot send the header,
// so a click fetches the file and saves the blob. Without a token the href works
// as it is (also for "copy link").
export function downloadLink(a, path, filename) {
  a.href = path;
  a.download = filename;
  a.addEventListener('click', async (ev) => {
    if (!getToken()) return;
    ev.preventDefault();
    const res = await request(path, { accept: '*/*' });
    const url = URL.createObjectURL(await res.blob());
    const tmp = document.createElement('a');
    tmp.href = url;
    tmp.download = filename;
    document.body.append(tmp);
    tmp.click();
    tmp.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  });
}

// Reads an SSE stream at `path` and calls onEvent(name, data) per event (data parsed
// as JSON when it is). Reconnects after the server's `retry` (3 s) when the stream
// ends or fails, until `signal` aborts or `onEvent` returns 'stop'. onState(text)
// is told "live", "reconnecting" or "ended".
export function stream(path, onEvent, { signal, onState = () => {} } = {}) {
  let retry = 3000;
  let stopped = false;
  const run = async () => {
    while (!signal?.aborted && !stopped) {
      try {
        const res = await request(path, { signal, accept: 'text/event-stream' });
        onState('live');
        const reader = res.body.pipeThrough(new TextDecoderStream()).getReader();
        let buf = '';
        for (;;) {
          const { value, done } = await reader.read();
          if (done) break;
          buf += value;
          let cut;
          while ((cut = buf.search(/\r?\n\r?\n/)) >= 0) {
            const block = buf.slice(0, cut);
            buf = buf.slice(cut).replace(/^\r?\n\r?\n/, '');
            let name = 'message';
            const data = [];
            for (const line of block.split(/\r?\n/)) {
              if (line.startsWith(':')) continue;
              const colon = line.indexOf(':');
              const field = colon < 0 ? line : line.slice(0, colon);
              const val = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
              if (field === 'event') name = val;
              else if (field === 'data') data.push(val);
              else if (field === 'retry' && /^\d+$/.test(val)) retry = Number(val);
            }
            if (!data.length) continue;
            let parsed = data.join('\n');
            try {
              parsed = JSON.parse(parsed);
            } catch {
              /* plain text data */
            }
            if (onEvent(name, parsed) === 'stop') {
              stopped = true;
              reader.cancel().catch(() => {});
              onState('ended');
              return;
            }
          }
        }
      } catch (e) {
        if (signal?.aborted) return;
        if (e instanceof ApiError && (e.status === 401 || e.status === 404)) {
          onState('ended');
          return;
        }
      }
      if (signal?.aborted || stopped) return;
      onState('reconnecting');
      await new Promise((r) => setTimeout(r, retry));
    }
  };
  run();
}
