#!/usr/bin/env bash
# dem-server under load with long histories (bench/RESULTS.md, "Service load"):
# two runs at once each write a 100,001-row history (a two-sphere scene, one row per
# step of 4 us for 0.4 s), while 50 clients poll (bench/service_load/load_client.cpp):
# 20 read a plot's history columns of the runs (1 s apart), 20 the run list (0.25 s
# apart), 10 open the runs' event streams (time to the first event). Each round
# starts a fresh server on a free loopback port and a fresh data folder, and ends
# when both runs have finished (at most 300 s). It prints the latency percentiles
# per route and how fast the runs' rows were stored, per round, then the median
# over the rounds per build; with two builds the rounds alternate A, B, A, B (the
# same machine load for both) and the ratios B/A close the table.
#
# Usage: bench/service_load.sh ROUNDS BIN_A [BIN_B]
#   BIN_*: bin folders of builds (dem-server; service_load and dem are taken from
#   BIN_A, so both builds run the same engine and load client).
set -euo pipefail
rounds=${1:?usage: bench/service_load.sh ROUNDS BIN_A [BIN_B]}
shift
(($# >= 1 && $# <= 2)) || { echo "usage: bench/service_load.sh ROUNDS BIN_A [BIN_B]" >&2; exit 2; }
bins=()
for b in "$@"; do bins+=("$(cd "$b" && pwd)"); done
loader="${bins[0]}/service_load"
engine="${bins[0]}/dem"
for exe in "$loader" "$engine" "${bins[@]/%//dem-server}"; do
  [[ -x "$exe" ]] || { echo "missing $exe (build first)" >&2; exit 2; }
done
work="$(mktemp -d "${TMPDIR:-/tmp}/service-load.XXXXXX")"
trap 'rm -rf "$work"' EXIT
cat >"$work/spec.json" <<'JSON'
{ "kind": "scene", "name": "100k history rows", "threads": 1, "duration": 0.4, "gravity": [0, 0, 0],
  "time": { "dt": 4e-6 }, "output": { "history_every": 4e-6 },
  "bodies": [ { "shape": { "sphere": { "radius": 0.005 } }, "position": [-0.02, 0, 0], "velocity": [-0.1, 0, 0] },
              { "shape": { "sphere": { "radius": 0.005 } }, "position": [0.02, 0, 0], "velocity": [0.1, 0, 0] } ] }
JSON

results="$work/results.txt"
: >"$results"
for ((r = 1; r <= rounds; ++r)); do
  for k in "${!bins[@]}"; do
    build=$([[ $k == 0 ]] && echo A || echo B)
    data="$work/data-$r-$build"
    log="$work/server-$r-$build.log"
    "${bins[$k]}/dem-server" --host 127.0.0.1 --port 0 --data "$data" --engine "$engine" --workers 2 \
      --max-threads 1 --checkpoint-every 600 >"$log" 2>&1 &
    pid=$!
    port=""
    for _ in $(seq 300); do
      port=$(sed -n 's/.*listening on http:\/\/127\.0\.0\.1:\([0-9][0-9]*\) (.*/\1/p' "$log" | head -1)
      [[ -n "$port" ]] && break
      sleep 0.1
    done
    [[ -n "$port" ]] || { echo "dem-server did not start: $(cat "$log")" >&2; kill "$pid"; exit 1; }
    ids=()
    for _ in 1 2; do
      ids+=("$(curl -sS -X POST -H 'Content-Type: application/json' --data @"$work/spec.json" \
        "http://127.0.0.1:$port/runs" | sed -n 's/.*"id":"\([0-9a-f]*\)".*/\1/p')")
    done
    load_before=$(cut -d' ' -f1-3 /proc/loadavg)
    out=$("$loader" --port "$port" --runs "${ids[0]},${ids[1]}" --seconds 300)
    load_after=$(cut -d' ' -f1-3 /proc/loadavg)
    kill -TERM "$pid"
    wait "$pid" || true
    rm -rf "$data"
    echo "$out" | sed "s/^/build=$build round=$r /" >>"$results"
    echo "build=$build round=$r load_before=\"$load_before\" load_after=\"$load_after\"" >>"$results"
    echo "round $r build $build (${bins[$k]}): load $load_before -> $load_after" >&2
    echo "$out" | sed 's/^/  /' >&2
  done
done

python3 - "$results" "${#bins[@]}" <<'PY'
import re, sys, statistics
from datetime import datetime
lines = open(sys.argv[1]).read().splitlines()
nbuilds = int(sys.argv[2])
kv = lambda s: dict(re.findall(r'(\w+)=("[^"]*"|\S+)', s))
routes, rates, loads = {}, {}, {}
def t(s): return datetime.fromisoformat(s.replace('Z', '+00:00'))
for line in lines:
    d = kv(line)
    b = d['build']
    if 'route' in d:
        for stat in ('p50_ms', 'p90_ms', 'p99_ms', 'max_ms', 'n', 'errors'):
            routes.setdefault((b, d['route'], stat), []).append(float(d[stat]))
    elif 'run' in d and d.get('started') and d.get('finished'):
        secs = (t(d['finished']) - t(d['started'])).total_seconds()
        rates.setdefault(b, []).append(int(d['rows']) / secs if secs > 0 else 0)
    elif 'load_before' in d:
        loads.setdefault(b, []).append(d['load_before'].strip('"') + ' -> ' + d['load_after'].strip('"'))
builds = ['A', 'B'][:nbuilds]
med = lambda v: statistics.median(v) if v else float('nan')
print('median over the rounds; latencies in ms')
print('| route | stat | ' + ' | '.join(builds) + (' | B/A |' if nbuilds == 2 else ' |'))
print('|---|---|' + '---|' * nbuilds + ('---|' if nbuilds == 2 else ''))
for route in ('history', 'list', 'events'):
    for stat in ('p50_ms', 'p90_ms', 'p99_ms', 'max_ms', 'n', 'errors'):
        vals = [med(routes.get((b, route, stat), [])) for b in builds]
        row = '| %s | %s | ' % (route, stat.replace('_ms', '')) + ' | '.join('%.1f' % v for v in vals)
        if nbuilds == 2:
            row += ' | %.2f' % (vals[1] / vals[0] if vals[0] else float('nan'))
        print(row + ' |')
vals = [med(rates.get(b, [])) for b in builds]
row = '| runs | rows stored per s (each) | ' + ' | '.join('%.0f' % v for v in vals)
if nbuilds == 2: row += ' | %.2f' % (vals[1] / vals[0] if vals[0] else float('nan'))
print(row + ' |')
for b in builds:
    print('load average (1, 5, 15 min) before -> after, build %s: %s' % (b, '; '.join(loads.get(b, []))))
PY
