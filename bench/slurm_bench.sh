#!/usr/bin/env bash
# dem-server with the Slurm launcher against the local one, on the single-node
# cluster of scripts/slurm-local.sh (2 CPUs), with a small fixed radial run
# (bench/specs/radial_small.json: 51 history rows, under a second of engine time).
#
#   bench/slurm_bench.sh latency [N]   submit -> first history row stored (GET
#                                      /runs/{id}/history polled every 10 ms), N runs
#                                      one after the other (default 7) on each
#                                      launcher: each time, the median and the range
#   bench/slurm_bench.sh queue [N]     N runs (default 200) queued in Slurm behind a
#                                      drained node: the server's memory (VmRSS) and
#                                      CPU time over 20 s of waiting, the latency of
#                                      GET /runs and GET /runs/{id} (50 requests each:
#                                      median, p95); then the node resumes and the
#                                      runs drain: the time until all have succeeded,
#                                      and the same N runs on the local launcher
#                                      (--workers 2) for comparison
#
# Needs root (slurmd), slurm-wlm, munge, curl, jq; BUILD (default build) holds the
# binaries. Every server listens on 127.0.0.1, every count and wait is bounded.
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:?usage: $0 latency|queue [N]}"
n="${2:-}"
build="${BUILD:-build}"
bin="$PWD/$build/bin"
spec="$PWD/bench/specs/radial_small.json"
work=$(mktemp -d /tmp/tube-slurm-bench-XXXXXX)
chmod 755 "$work"
servers=()
cleanup() {
  for p in "${servers[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  bash scripts/slurm-local.sh stop "$work/cluster" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

now() { date +%s.%N; }
# calc EXPR [FORMAT]: awk arithmetic (no bc needed).
calc() { awk "BEGIN { printf \"${2:-%.1f}\", $1 }"; }
# start_server NAME ARGS...: a dem-server on a free port; sets $url.
start_server() {
  local name="$1"
  shift
  "$bin/dem-server" --data "$work/$name" --port 0 --max-queued-per-user 100000 "$@" >"$work/$name.log" 2>&1 &
  servers+=($!)
  server_pid=$!
  for _ in $(seq 300); do
    port=$(sed -n 's/.*listening on http:\/\/127.0.0.1:\([0-9][0-9]*\) (.*/\1/p' "$work/$name.log" | head -n 1)
    [ -n "$port" ] && break
    sleep 0.05
  done
  [ -n "$port" ] || { cat "$work/$name.log"; exit 1; }
  url="http://127.0.0.1:$port"
}
submit() { curl -sS -X POST -H 'Content-Type: application/json' --data @"$spec" "$url/runs" | jq -r .id; }
state() { curl -sS "$url/runs/$1" | jq -r .state; }
# wait_for SECONDS PAUSE COMMAND...: runs COMMAND every PAUSE seconds until it succeeds
# (status 0) or SECONDS have passed (status 1).
wait_for() {
  local end=$(($(date +%s) + $1)) pause="$2"
  shift 2
  while [ "$(date +%s)" -lt "$end" ]; do
    "$@" && return 0
    sleep "$pause"
  done
  return 1
}
# The predicates wait_for polls; each leaves what it read in a variable for the report.
is_final() {
  run_state=$(state "$1")
  case "$run_state" in succeeded | failed | canceled) return 0 ;; esac
  return 1
}
has_rows() { [ "$(curl -sS "$url/runs/$1/history?columns=step" | jq '.rows | length')" -gt 0 ]; }
all_in_slurm() {
  jobs=$(curl -sS "$url/runs?state=queued&limit=1000" | jq '[.runs[] | select(.slurm_job_id != null)] | length')
  [ "$jobs" -ge "$1" ]
}
drained() { [ "$(curl -sS "$url/service-info" | jq '.runs.queued + .runs.running')" -eq 0 ]; }
wait_final() { if wait_for 600 0.1 is_final "$1"; then echo "$run_state"; else echo timeout; fi; }
# Median and range of the numbers on stdin.
stats() { sort -g | awk '{ v[NR] = $1 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
  printf "median %.3f s (min %.3f, max %.3f, %d runs)\n", m, v[1], v[NR], NR }'; }
# Median and 95th percentile (ms) of the seconds on stdin.
ms_stats() { sort -g | awk '{ v[NR] = $1 * 1000 } END { m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
  p = v[int(0.95 * NR + 0.999)]; printf "median %.1f ms, p95 %.1f ms (%d requests)", m, p, NR }'; }

first_row_latency() {
  local id t0 t1
  t0=$(now)
  id=$(submit)
  wait_for 300 0.01 has_rows "$id" || true
  t1=$(now)
  [ "$(wait_final "$id")" = succeeded ] || { echo "run $id did not succeed" >&2; exit 1; }
  calc "$t1 - $t0" %.3f
  echo
}

cpu_ticks() { awk '{ print $14 + $15 }' "/proc/$1/stat"; }
rss_kb() { awk '/^VmRSS/ { print $2 }' "/proc/$1/status"; }

echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg), $(date -u +%Y-%m-%dT%H:%MZ)"
bash scripts/slurm-local.sh start "$work/cluster" --cpus 2 >"$work/cluster.env"
# shellcheck disable=SC1091
source "$work/cluster.env"

case "$mode" in
latency)
  n="${n:-7}"
  start_server local --workers 2 --max-threads 1
  for _ in $(seq "$n"); do first_row_latency; done >"$work/local.txt"
  echo "local launcher: submit -> first history row: $(stats <"$work/local.txt")"
  start_server slurm --launcher slurm --max-threads 2
  for _ in $(seq "$n"); do first_row_latency; done >"$work/slurm.txt"
  echo "slurm launcher: submit -> first history row: $(stats <"$work/slurm.txt")"
  ;;
queue)
  n="${n:-200}"
  scontrol update nodename=tube1 state=drain reason=bench
  start_server slurm --launcher slurm --max-threads 2
  pid=$server_pid
  rss0=$(rss_kb "$pid")
  t0=$(now)
  ids=()
  for _ in $(seq "$n"); do ids+=("$(submit)"); done
  t1=$(now)
  echo "submitted $n runs in $(calc "$t1 - $t0" %.1f) s"
  # Until every run has its job.
  wait_for 300 0.5 all_in_slurm "$n" || true
  t2=$(now)
  echo "all $jobs in Slurm after $(calc "$t2 - $t0" %.1f) s; squeue: $(squeue -h -t PENDING | wc -l) pending"
  echo "reasons: $(curl -sS "$url/runs?state=queued&limit=1000" | jq -r '[.runs[].queue_reason] | group_by(.) | map("\(.[0]) x\(length)") | join(", ")')"
  c0=$(cpu_ticks "$pid")
  sleep 20
  c1=$(cpu_ticks "$pid")
  hz=$(getconf CLK_TCK)
  echo "server while $n runs wait: VmRSS $(rss_kb "$pid") kB (before submitting: $rss0 kB), CPU $(calc "($c1 - $c0) / $hz / 20 * 100" %.2f) % of a core over 20 s"
  for _ in $(seq 50); do curl -sS -o /dev/null -w '%{time_total}\n' "$url/runs"; done >"$work/list.txt"
  for _ in $(seq 50); do curl -sS -o /dev/null -w '%{time_total}\n' "$url/runs?limit=1000"; done >"$work/list_all.txt"
  one="${ids[$((n / 2))]}"
  for _ in $(seq 50); do curl -sS -o /dev/null -w '%{time_total}\n' "$url/runs/$one"; done >"$work/run.txt"
  echo "GET /runs (50 runs): $(ms_stats <"$work/list.txt")"
  echo "GET /runs?limit=1000 ($n runs): $(ms_stats <"$work/list_all.txt")"
  echo "GET /runs/{id}: $(ms_stats <"$work/run.txt")"
  scontrol update nodename=tube1 state=resume
  t3=$(now)
  wait_for 1800 1 drained || true
  t4=$(now)
  ok=$(curl -sS "$url/service-info" | jq .runs.succeeded)
  echo "slurm: $ok of $n succeeded, drained in $(calc "$t4 - $t3" %.1f) s after the node resumed; server CPU $(calc "($(cpu_ticks "$pid") - $c1) / $hz" %.1f) s, VmRSS $(rss_kb "$pid") kB"
  start_server local --workers 2 --max-threads 1
  lpid=$server_pid
  t5=$(now)
  for _ in $(seq "$n"); do submit >/dev/null; done
  echo "local: submitted $n runs in $(calc "$(now) - $t5" %.1f) s"
  wait_for 1800 1 drained || true
  t6=$(now)
  ok=$(curl -sS "$url/service-info" | jq .runs.succeeded)
  echo "local (--workers 2): $ok of $n succeeded in $(calc "$t6 - $t5" %.1f) s from the first submit; server CPU $(calc "$(cpu_ticks "$lpid") / $hz" %.1f) s, VmRSS $(rss_kb "$lpid") kB"
  ;;
*)
  echo "usage: $0 latency|queue [N]" >&2
  exit 2
  ;;
esac
