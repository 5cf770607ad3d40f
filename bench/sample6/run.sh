#!/usr/bin/env bash
# Paper sample 6 (Table 1: 203 shells, mould D = 11 cm, h0 ~ 13.5 cm): deposition,
# then oedometric compression of the deposited sample, through the real `dem` CLI,
# then bench/sample6/report.py writes OUT_DIR/report.md and SVG plots against the paper.
#
# Usage: bench/sample6/run.sh [--fresh] [BUILD_DIR] [OUT_DIR]
#   BUILD_DIR  default: build (its bin/dem is run)
#   OUT_DIR    default: data/bench/sample6 (git-ignored)
#   --fresh    ignore finished phases and checkpoints in OUT_DIR: run both phases anew
#
# Re-running resumes: a phase whose result.h5 exists, whose NDJSON ends with its
# summary and whose spec is unchanged is skipped; a phase interrupted with a
# checkpoint (OUT/<phase>/checkpoint) is continued with `dem run ... --resume`
# (its NDJSON is appended to; the report keeps the last row of each step).
# A phase that runs anew also runs every later phase anew.
#
# Environment:
#   SAMPLE6_PRESET      Table 1 preset of the deposition (default 6; "none": no preset)
#   SAMPLE6_DEPOSITION  a whole deposition spec (JSON) replacing the default one, e.g.
#                       '{"kind":"deposition","deposition":{"clusters":20,"mould_diameter":0.08}}'
#   SAMPLE6_OEDOMETER   a whole oedometer spec (JSON) replacing the default one; its
#                       oedometer.sample is set to OUT/deposition/result.h5 unless given
#   SAMPLE6_EXTRA       a JSON object merged (recursively) into both specs, e.g.
#                       '{"time":{"dt":1e-7}}'
#   SAMPLE6_THREADS     passed as `dem run --threads N`
#   SAMPLE6_PROGRESS    seconds between progress lines on stderr (default 60; 0: none)
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"

fresh=0
args=()
for a in "$@"; do
  case "$a" in
    --fresh) fresh=1 ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    -*) echo "run.sh: unknown option $a" >&2; exit 2 ;;
    *) args+=("$a") ;;
  esac
done
[ "${#args[@]}" -le 2 ] || { echo "usage: bench/sample6/run.sh [--fresh] [BUILD_DIR] [OUT_DIR]" >&2; exit 2; }

abspath() { case "$1" in /*) printf '%s\n' "$1" ;; *) printf '%s\n' "$PWD/$1" ;; esac; }
build="$(abspath "${args[0]:-$root/build}")"
out="$(abspath "${args[1]:-$root/data/bench/sample6}")"
dem="$build/bin/dem"
[ -x "$dem" ] || { echo "run.sh: no $dem: build first (scripts/test.sh or cmake --build $build)" >&2; exit 2; }
command -v python3 >/dev/null || { echo "run.sh: python3 is needed (specs and report)" >&2; exit 2; }
mkdir -p "$out"

# make_spec PHASE: prints the spec of PHASE (deposition | oedometer) as JSON.
make_spec() {
  SAMPLE6_PHASE="$1" SAMPLE6_OUT="$out" python3 - <<'PY'
import json, os, sys

def env_json(name):
    text = os.environ.get(name, "").strip()
    if not text:
        return None
    try:
        value = json.loads(text)
    except ValueError as err:
        sys.exit("run.sh: %s is not valid JSON: %s" % (name, err))
    if not isinstance(value, dict):
        sys.exit("run.sh: %s must be a JSON object" % name)
    return value

def merge(base, extra):
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            merge(base[key], value)
        else:
            base[key] = value
    return base

phase = os.environ["SAMPLE6_PHASE"]
out = os.environ["SAMPLE6_OUT"]
if phase == "deposition":
    spec = env_json("SAMPLE6_DEPOSITION")
    if spec is None:
        spec = {"kind": "deposition", "name": "paper sample 6", "deposition": {}}
        preset = os.environ.get("SAMPLE6_PRESET", "6").strip() or "6"
        if preset.lower() != "none":
            try:
                spec["deposition"]["preset"] = int(preset)
            except ValueError:
                sys.exit("run.sh: SAMPLE6_PRESET must be 1..6 or none (got %r)" % preset)
else:
    spec = env_json("SAMPLE6_OEDOMETER")
    if spec is None:
        spec = {"kind": "oedometer", "name": "paper sample 6", "oedometer": {}}
    spec.setdefault("oedometer", {}).setdefault(
        "sample", {"file": os.path.join(out, "deposition", "result.h5")})
extra = env_json("SAMPLE6_EXTRA")
if extra:
    merge(spec, extra)
print(json.dumps(spec, indent=2, sort_keys=False))
PY
}

# finished PHASE: true if OUT/PHASE/result.h5 exists and the NDJSON ends with a summary.
finished() {
  [ -f "$out/$1/result.h5" ] && [ -f "$out/$1.ndjson" ] &&
    tail -n 1 "$out/$1.ndjson" | grep -q '"type" *: *"summary"'
}

# progress_monitor FILE: prints the latest progress record of FILE every SAMPLE6_PROGRESS s.
progress_monitor() {
  local every="${SAMPLE6_PROGRESS:-60}" line shown="" sleeper=""
  [ "$every" != 0 ] || return 0
  trap '[ -z "$sleeper" ] || kill "$sleeper" 2>/dev/null; exit 0' TERM
  while :; do
    sleep "$every" & sleeper=$!
    wait "$sleeper" || true
    line="$(grep '"type":"progress"' "$1" 2>/dev/null | tail -n 1)" || true
    [ -n "$line" ] && [ "$line" != "$shown" ] || continue
    shown="$line"
    printf '%s\n' "$line" | python3 -c '
import json, sys
p = json.loads(sys.stdin.read())
print("  %s: %5.1f %% (step %s, %.0f steps/s, about %.0f min left)" % (sys.argv[1],
      100 * p.get("fraction", 0), p.get("step", "?"), p.get("steps_per_second", 0),
      p.get("eta_seconds", 0) / 60), file=sys.stderr)' "$(basename "$1" .ndjson)" || true
  done
}

upstream_ran=0
failed=0
for phase in deposition oedometer; do
  spec="$out/$phase.json"
  new_spec="$(make_spec "$phase")"
  same_spec=0
  if [ -f "$spec" ] && [ "$(cat "$spec")" = "$new_spec" ]; then same_spec=1; fi
  keep=$(( same_spec == 1 && fresh == 0 && upstream_ran == 0 ))

  if [ "$keep" = 1 ] && finished "$phase"; then
    echo "$phase: finished already in $out/$phase (unchanged spec; --fresh to run it again)"
    continue
  fi
  resume=()
  if [ "$keep" = 1 ] && [ -e "$out/$phase/checkpoint" ]; then
    resume=(--resume)
    mode=resume
  else
    # A fresh start: nothing of an earlier run of this phase may be mixed in.
    rm -rf "$out/$phase" "$out/$phase.ndjson" "$out/$phase.log" "$out/$phase.times"
    printf '%s\n' "$new_spec" > "$spec"
    mode=fresh
  fi
  cmd=("$dem" run "$spec" --out "$out/$phase")
  [ -z "${SAMPLE6_THREADS:-}" ] || cmd+=(--threads "$SAMPLE6_THREADS")
  cmd+=("${resume[@]}")

  echo "$phase: $mode run: ${cmd[*]} >> $out/$phase.ndjson"
  progress_monitor "$out/$phase.ndjson" &
  monitor=$!
  t0="$(date +%s.%N)"
  rc=0
  "${cmd[@]}" >> "$out/$phase.ndjson" 2> >(tee -a "$out/$phase.log" >&2) || rc=$?
  t1="$(date +%s.%N)"
  kill "$monitor" 2>/dev/null || true
  wait "$monitor" 2>/dev/null || true
  # start end exit-code mode: report.py sums the wall time of all the lines.
  echo "$t0 $t1 $rc $mode" >> "$out/$phase.times"
  upstream_ran=1
  wall="$(python3 -c "print('%.1f' % ($t1 - $t0))")"
  if [ "$rc" != 0 ]; then
    echo "$phase: dem exited with $rc after $wall s (log: $out/$phase.log)" >&2
    failed=$rc
    break
  fi
  echo "$phase: done in $wall s"
done

if python3 "$here/report.py" "$out"; then
  echo "report: $out/report.md (plots: $out/fig_*.svg)"
else
  echo "run.sh: no report (report.py failed)" >&2
  [ "$failed" != 0 ] || failed=1
fi
exit "$failed"
