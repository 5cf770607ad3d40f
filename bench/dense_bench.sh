#!/usr/bin/env bash
# Steps per second of engine builds on one saved state: a checkpoint of a dense,
# half-broken sample (late in a compression, where the hours of a validation run
# go), resumed by each build in turn for a fixed wall time. The builds take turns
# (A B C A B C ...), so each sees the same machine on average; the figure is
# the median over the turns of the steps/s in the last progress record (a resumed
# run counts only its own steps). Builds other than the one that wrote the
# checkpoint need `--resume-any-engine` (from 80fa0a1 on).
#
# Usage: bench/dense_bench.sh CHECKPOINT_DIR SECONDS TURNS THREADS DEM [DEM ...]
#   CHECKPOINT_DIR  holds `checkpoint` and `spec.json` (the spec it was written with)
# Making a state (once; kill it with SIGTERM when it is far enough: it checkpoints):
#   dem run bench/specs/sample6_fast_oedometer.json --out data/bench/dense/run --checkpoint-every 60
#   cp bench/specs/sample6_fast_oedometer.json data/bench/dense/run/spec.json
set -euo pipefail
[ $# -ge 5 ] || { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
src="$1" seconds="$2" turns="$3" threads="$4"
shift 4
[ -f "$src/checkpoint" ] && [ -f "$src/spec.json" ] || { echo "dense_bench.sh: $src needs checkpoint and spec.json" >&2; exit 2; }
scratch="$(mktemp -d /tmp/tube-dense-bench-XXXXXX)"
trap 'rm -rf "$scratch"' EXIT
declare -A rates
for ((t = 1; t <= turns; t++)); do
  k=0
  for dem in "$@"; do
    k=$((k + 1))
    out="$scratch/run$k"
    rm -rf "$out"
    mkdir -p "$out"
    cp "$src/checkpoint" "$out/checkpoint"
    "$dem" run "$src/spec.json" --out "$out" --threads "$threads" --checkpoint-every 0 \
      --resume --resume-any-engine > "$out.ndjson" 2> "$out.log" &
    pid=$!
    sleep "$seconds"
    kill -TERM "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    rate="$(grep '"type":"progress"' "$out.ndjson" | tail -n 1 | python3 -c 'import json,sys; print(json.loads(sys.stdin.read())["steps_per_second"])' 2>/dev/null || echo nan)"
    rates[$k]="${rates[$k]:-} $rate"
    echo "turn $t, build $k ($("$dem" version 2>/dev/null | head -n 1)): $rate steps/s"
  done
done
k=0
base=""
for dem in "$@"; do
  k=$((k + 1))
  med="$(python3 -c 'import sys, statistics; v=[float(x) for x in sys.argv[1:] if x != "nan"]; print(statistics.median(v) if v else float("nan"))' ${rates[$k]})"
  [ -n "$base" ] || base="$med"
  echo "build $k: median $med steps/s over $turns turns of ${seconds} s; ratio to build 1: $(python3 -c "print('%.3f' % ($med / $base))")  ($dem)"
done
