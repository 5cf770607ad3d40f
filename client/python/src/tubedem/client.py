"""The HTTP client of dem-server (DESIGN.md section 6 and the campaign routes).

Every method is one or a few requests; JSON answers come back as dicts and lists.
Errors of the server (application/problem+json) raise ApiError; a server that cannot
be reached raises ServerUnreachable.
"""

import json
import os
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

FINAL = ("succeeded", "failed", "canceled")


class ApiError(Exception):
    """An error answer of dem-server: status, title, detail and, for an invalid spec or
    campaign, errors ([{"pointer": ..., "message": ...}, ...])."""

    def __init__(self, status, problem):
        self.status = status
        self.problem = problem if isinstance(problem, dict) else {"detail": str(problem)}
        self.title = self.problem.get("title", "")
        self.detail = self.problem.get("detail", "")
        self.errors = self.problem.get("errors") or []
        lines = [f"{self.title} ({status}): {self.detail}"]
        lines += [f"  {e.get('pointer', '')}: {e.get('message', '')}" for e in self.errors]
        super().__init__("\n".join(lines))


class ServerUnreachable(ConnectionError):
    """dem-server did not answer (not running, wrong URL, connection dropped)."""


def _pandas():
    try:
        import pandas  # noqa: PLC0415 (optional dependency)
    except ImportError as e:  # pragma: no cover - depends on the machine
        raise ImportError("frame=True needs pandas (Debian: apt-get install python3-pandas; or pip install pandas)") from e
    return pandas


class _Progress:
    """One progress line on a stream: redrawn in place on a terminal, else one line per
    state change and per 10 % (so logs stay short)."""

    def __init__(self, label, stream):
        self.label = label
        self.stream = stream
        self.terminal = hasattr(stream, "isatty") and stream.isatty()
        self.last = None
        self.width = 0

    def update(self, fraction, state):
        fraction = min(max(fraction or 0.0, 0.0), 1.0)
        filled = int(fraction * 30 + 1e-9)
        line = f"{self.label} [{'#' * filled}{'-' * (30 - filled)}] {fraction * 100:5.1f}% {state}"
        if self.terminal:
            self.stream.write("\r" + line + " " * max(0, self.width - len(line)))
            self.width = len(line)
        else:
            key = (state, int(fraction * 10 + 1e-9))
            if key == self.last:
                return
            self.last = key
            self.stream.write(line + "\n")
        self.stream.flush()

    def finish(self):
        if self.terminal and self.width:
            self.stream.write("\n")
            self.stream.flush()


def stats_rows(stats, fields=None):
    """GET /campaigns/{id}/stats as flat rows: one dict per stage, parameter point and
    summary field, with the varied parameters as keys (their JSON pointers), and
    count, mean, std (sample, n - 1), min, max, plus the point's succeeded and failed
    member counts."""
    rows = []
    params = stats.get("parameters", [])
    for g in stats.get("groups", []):
        names = fields if fields is not None else list(g.get("fields", {}))
        for name in names:
            s = g.get("fields", {}).get(name) or {"count": 0, "mean": None, "std": None, "min": None, "max": None}
            row = {"stage": g.get("stage"), "kind": g.get("kind")}
            for p in params:
                row[p] = g.get("point", {}).get(p)
            row.update({"field": name, "count": s["count"], "mean": s["mean"], "std": s["std"], "min": s["min"],
                        "max": s["max"], "succeeded": g.get("succeeded"), "failed": g.get("failed")})
            rows.append(row)
    return rows


class Client:
    """A dem-server at `server` (default $TUBE_SERVER, else http://127.0.0.1:8080),
    with an API token when the server has tokens (default $TUBE_TOKEN)."""

    def __init__(self, server=None, token=None, timeout=60.0):
        self.server = (server or os.environ.get("TUBE_SERVER") or "http://127.0.0.1:8080").rstrip("/")
        self.token = token if token is not None else os.environ.get("TUBE_TOKEN") or None
        self.timeout = timeout

    # ---- HTTP ---------------------------------------------------------------------

    def request(self, method, path, body=None, params=None, raw=False):
        """One request; the JSON answer (None for 204), or the bytes with raw=True."""
        url = self.server + path
        if params:
            url += "?" + urllib.parse.urlencode({k: v for k, v in params.items() if v is not None}, safe="/,")
        data = None
        headers = {"Accept": "application/json"}
        if body is not None:
            data = body.encode() if isinstance(body, str) else json.dumps(body).encode()
            headers["Content-Type"] = "application/json"
        if self.token:
            headers["Authorization"] = "Bearer " + self.token
        req = urllib.request.Request(url, data=data, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=self.timeout) as res:
                content = res.read()
                if raw:
                    return content
                return json.loads(content) if content else None
        except urllib.error.HTTPError as e:
            text = e.read().decode(errors="replace")
            try:
                problem = json.loads(text)
            except ValueError:
                problem = {"title": e.reason, "detail": text[:300]}
            raise ApiError(e.code, problem) from None
        except (urllib.error.URLError, ConnectionError, TimeoutError) as e:
            raise ServerUnreachable(f"{self.server}: {getattr(e, 'reason', e)}") from None

    def get(self, path, **params):
        return self.request("GET", path, params=params or None)

    @staticmethod
    def _spec(spec):
        if isinstance(spec, (str, os.PathLike)) and not str(spec).lstrip().startswith("{"):
            with open(spec, encoding="utf-8") as f:
                return f.read()
        return spec

    # ---- runs ---------------------------------------------------------------------

    def submit(self, spec):
        """Submits a run spec (a dict, JSON text or a file name); returns the run."""
        return self.request("POST", "/runs", body=self._spec(spec))

    def run(self, run_id):
        return self.get(f"/runs/{run_id}")

    def runs(self, state=None, kind=None, limit=None):
        """Every run visible to the caller (all pages), newest first."""
        out, token = [], None
        while True:
            page = self.get("/runs", state=state, kind=kind, limit=limit or 1000, page_token=token)
            out += page["runs"]
            token = page.get("next_page_token")
            if not token or (limit and len(out) >= limit):
                return out[:limit] if limit else out

    def wait(self, run_id, progress=True, poll=1.0, timeout=None):
        """Polls the run until it ends; returns it. progress: True (a bar on stderr), a
        stream, or False."""
        bar = self._bar(progress, f"run {run_id}")
        end = time.monotonic() + timeout if timeout else None
        try:
            while True:
                run = self._poll(lambda: self.run(run_id))
                if bar:
                    bar.update(1.0 if run["state"] == "succeeded" else run.get("progress", 0), run["state"])
                if run["state"] in FINAL:
                    return run
                if end and time.monotonic() > end:
                    raise TimeoutError(f"run {run_id} is still {run['state']} after {timeout} s")
                time.sleep(poll)
        finally:
            if bar:
                bar.finish()

    def history(self, run_id, columns=None, frame=False):
        """The run's history: a list of dicts (one per row, column name -> value), or a
        pandas DataFrame with frame=True."""
        h = self.get(f"/runs/{run_id}/history", columns=",".join(columns) if columns else None)
        if frame:
            return _pandas().DataFrame(h["rows"], columns=h["columns"])
        return [dict(zip(h["columns"], row)) for row in h["rows"]]

    def log(self, run_id):
        return self.request("GET", f"/runs/{run_id}/log", raw=True).decode(errors="replace")

    def download(self, run_id, path=None):
        """Saves the run's result.h5 as `path` (default <id>.h5), written to a temporary
        name and renamed: the file is complete or absent. Returns the path."""
        path = os.fspath(path or f"{run_id}.h5")
        tmp = f"{path}.part-{os.getpid()}"
        try:
            with open(tmp, "wb") as f:
                f.write(self.request("GET", f"/runs/{run_id}/result.h5", raw=True))
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        return path

    def cancel(self, run_id):
        return self.request("POST", f"/runs/{run_id}/cancel")

    def delete(self, run_id):
        self.request("DELETE", f"/runs/{run_id}")

    # ---- campaigns ----------------------------------------------------------------

    def submit_campaign(self, campaign):
        """Submits a campaign ({name, base, vary, seeds, then}: a dict, JSON text or a
        file name); returns it with its members."""
        return self.request("POST", "/campaigns", body=self._spec(campaign))

    def campaign(self, campaign_id):
        return self.get(f"/campaigns/{campaign_id}")

    def campaigns(self):
        out, token = [], None
        while True:
            page = self.get("/campaigns", limit=1000, page_token=token)
            out += page["campaigns"]
            token = page.get("next_page_token")
            if not token:
                return out

    def wait_campaign(self, campaign_id, progress=True, poll=1.0, timeout=None):
        """Polls the campaign until every member has ended; returns it. One progress
        bar for the whole campaign (the members' mean progress)."""
        bar = self._bar(progress, f"campaign {campaign_id}")
        end = time.monotonic() + timeout if timeout else None
        try:
            while True:
                k = self._poll(lambda: self.campaign(campaign_id))
                counts = k.get("counts", {})
                state = f"{k['state']} {k['finished']}/{k['members_total']}"
                if counts.get("failed"):
                    state += f", {counts['failed']} failed"
                if bar:
                    bar.update(k.get("progress", 0), state)
                if k["finished"] >= k["members_total"]:
                    return k
                if end and time.monotonic() > end:
                    raise TimeoutError(f"campaign {campaign_id} is still {k['state']} after {timeout} s")
                time.sleep(poll)
        finally:
            if bar:
                bar.finish()

    def campaign_table(self, campaign_id, columns=None, frame=False):
        """One row per member (id, stage, kind, state, seed, the varied parameters by
        their pointers, summary fields): list of dicts or a DataFrame."""
        t = self.get(f"/campaigns/{campaign_id}/table", columns=",".join(columns) if columns else None)
        if frame:
            return _pandas().DataFrame(t["rows"], columns=t["columns"])
        return [dict(zip(t["columns"], row)) for row in t["rows"]]

    def campaign_stats(self, campaign_id, fields=None, frame=False):
        """Per stage, parameter point and numeric summary field: count, mean, std
        (sample, n - 1), min, max over the succeeded members (stats_rows); list of dicts
        or a DataFrame. The raw answer: get(f"/campaigns/{id}/stats")."""
        rows = stats_rows(self.get(f"/campaigns/{campaign_id}/stats"), fields)
        return _pandas().DataFrame(rows) if frame else rows

    def campaign_history(self, campaign_id, column, x="time", stage=None, points=None, frame=False):
        """The members' curves of `column` against `x` on one grid, per parameter point
        with mean, std and count per grid point (the server's answer as a dict), or with
        frame=True a long DataFrame: the point's parameters, x, count, mean, std."""
        h = self.get(f"/campaigns/{campaign_id}/history", column=column, x=x, stage=stage, points=points)
        if not frame:
            return h
        rows = []
        for g in h["groups"]:
            for k, xv in enumerate(h["x_values"]):
                row = dict(g["point"])
                row.update({h["x"]: xv, "count": g["count"][k], "mean": g["mean"][k], "std": g["std"][k]})
                rows.append(row)
        return _pandas().DataFrame(rows)

    def cancel_campaign(self, campaign_id):
        return self.request("POST", f"/campaigns/{campaign_id}/cancel")

    def delete_campaign(self, campaign_id):
        self.request("DELETE", f"/campaigns/{campaign_id}")

    # ---- helpers --------------------------------------------------------------------

    @staticmethod
    def _bar(progress, label):
        if progress is True:
            return _Progress(label, sys.stderr)
        if progress:
            return _Progress(label, progress)
        return None

    @staticmethod
    def _poll(fetch, attempts=5, delay=1.0):
        """fetch(), retried while the server is unreachable (a restart), up to `attempts`
        times in a row."""
        for k in range(attempts):
            try:
                return fetch()
            except ServerUnreachable:
                if k + 1 == attempts:
                    raise
                time.sleep(delay)
        raise AssertionError("unreachable")
