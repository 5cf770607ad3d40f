#!/usr/bin/env bash
# The dt-halving check of sample 6 (README: "Does the time step matter?"): the
# deposited sample of OUT (default data/bench/sample6) compressed again with
# time.dt_fraction 0.2 (the step halved) and 0.38 (a control), each in its own
# directory OUT-dt<f>, one thread each, side by side. Running it again resumes
# both from their checkpoints (the specs are built the same way each time, which
# run.sh needs to resume). Then: python3 bench/sample6/compare.py OUT OUT-dt0.2 OUT-dt0.38
#
# Usage: bench/sample6/dt_runs.sh BUILD_DIR [OUT]
#   BUILD_DIR  its bin/dem runs both; keep it in a folder of its own while the runs
#              last (a checkpoint resumes only with the build that wrote it)
# Environment:
#   SAMPLE6_DT_MAX_STRAIN  stop both at this eps_a (default: the spec's 0.60). A
#                          session's machine does not outlive it: 0.30 makes the
#                          halved step (~4.3 M steps) fit in one, beside the control
#   SAMPLE6_DT_FRACTIONS   the dt_fraction values (default "0.2 0.38"); add 0.4 for
#                          a reference of the same length as the others
#   SAMPLE6_DT_CPUS        one CPU per fraction, in order, each run pinned to it
#                          (taskset), e.g. "0 1 1" with "0.2 0.4 0.38": the halved
#                          step has a core to itself and the two others share the
#                          second, so all three reach the same strain at one time
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
[ $# -ge 1 ] && [ $# -le 2 ] || { sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
build="$1"
out="${2:-$root/data/bench/sample6}"
[ -f "$out/deposition/result.h5" ] || { echo "dt_runs.sh: no deposited sample in $out (run bench/sample6/run.sh first)" >&2; exit 2; }
pids=()
read -r -a cpus <<< "${SAMPLE6_DT_CPUS:-}"
read -r -a fractions <<< "${SAMPLE6_DT_FRACTIONS:-0.2 0.38}"
if ((${#cpus[@]})); then
  ((${#cpus[@]} == ${#fractions[@]})) || { echo "dt_runs.sh: SAMPLE6_DT_CPUS needs one CPU per fraction (${#fractions[@]})" >&2; exit 2; }
  command -v taskset >/dev/null || { echo "dt_runs.sh: SAMPLE6_DT_CPUS needs taskset (util-linux)" >&2; exit 2; }
fi
max_strain="${SAMPLE6_DT_MAX_STRAIN:-}"
oed_extra=""
[ -z "$max_strain" ] || oed_extra='"max_strain":'"$max_strain"
for i in "${!fractions[@]}"; do
  f="${fractions[$i]}"
  pin=()
  ((${#cpus[@]})) && pin=(taskset -c "${cpus[$i]}")
  o="$out-dt$f"
  mkdir -p "$o"
  if [ ! -f "$o/deposition/result.h5" ]; then  # the same deposited sample, and its records
    cp -r "$out/deposition" "$o/"
    cp "$out"/deposition.json "$out"/deposition.ndjson "$out"/deposition.log "$out"/deposition.times "$o/"
  fi
  SAMPLE6_THREADS=1 SAMPLE6_PROGRESS=300 \
  SAMPLE6_OEDOMETER='{"kind":"oedometer","name":"paper sample 6, dt_fraction '$f'","time":{"dt_fraction":'$f'},"oedometer":{'"$oed_extra"'}}' \
    "${pin[@]}" "$here/run.sh" "$build" "$o" > "$o/run.out" 2>&1 &
  pids+=($!)
  echo "dt_fraction $f: $o (log: $o/run.out${pin:+, on CPU ${cpus[$i]}})"
done
rc=0
for p in "${pids[@]}"; do wait "$p" || rc=$?; done
exit "$rc"
