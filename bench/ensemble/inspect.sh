#!/usr/bin/env bash
# What carries the load along an oedometer of bench/ensemble/run.py: `dem inspect`
# on copies of its checkpoint taken as it ran, one contact_load record each,
# into RUN_DIR/inspect/NAME-STEP.json (report.py tabulates them: section 3).
#
# Usage: bench/ensemble/inspect.sh DEM RUN_DIR NAME CHECKPOINT [CHECKPOINT ...]
#   DEM         a dem binary with `inspect` (e4cd89b on); it reads checkpoints of
#               older builds too
#   RUN_DIR     the runner's OUT_DIR: NAME.spec.json is the job's spec
#   CHECKPOINT  copies of RUN_DIR/NAME/checkpoint (never the live file of a
#               running job: it is replaced as the run goes), e.g. taken every
#               10 min by a loop of `cp`
set -euo pipefail
[ $# -ge 4 ] || { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
dem="$1" run_dir="$2" name="$3"
shift 3
spec="$run_dir/$name.spec.json"
[ -f "$spec" ] || { echo "inspect.sh: no spec $spec" >&2; exit 2; }
mkdir -p "$run_dir/inspect"
for ckpt in "$@"; do
  tmp="$(mktemp -d /tmp/tube-inspect-XXXXXX)"
  cp "$ckpt" "$tmp/checkpoint"
  if "$dem" inspect "$spec" --out "$tmp" > "$tmp/record.json" 2> "$tmp/log"; then
    step="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["step"])' "$tmp/record.json")"
    mv "$tmp/record.json" "$run_dir/inspect/$name-$step.json"
    echo "$ckpt: step $step -> $run_dir/inspect/$name-$step.json"
  else
    echo "inspect.sh: $ckpt: $(tail -n 1 "$tmp/log")" >&2
  fi
  rm -rf "$tmp"
done
