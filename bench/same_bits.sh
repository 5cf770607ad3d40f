#!/usr/bin/env bash
# Do two engine builds give the same bits? For an optimisation that must not
# change results (a faster neighbour list, another loop order): runs one spec
# with each `dem` binary, then compares their NDJSON outputs record by record
# (history rows, events and the summary, every number at full precision), leaving
# out only what measures the machine (wall time, rates, ETA, the engine version).
# Also prints each run's wall time and their ratio (one after the other: the
# machine is shared, so repeat it before quoting a ratio).
#
# Usage: bench/same_bits.sh DEM_A DEM_B SPEC.json [THREADS] [OUT_DIR]
#   THREADS  dem run --threads (default 1)
#   OUT_DIR  default: data/bench/same_bits (git-ignored)
#   IGNORE   (environment) more summary keys to leave out, comma-separated, for a
#            change that is meant to alter them: IGNORE=neighbor_rebuilds for
#            another rebuild trigger (the trajectory must still be the same bits)
# Exit status 0 if the outputs are the same, 1 if they differ, 2 on bad usage.
set -euo pipefail
[ $# -ge 3 ] && [ $# -le 5 ] || { sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
a="$1" b="$2" spec="$3" threads="${4:-1}"
out="${5:-$(cd "$(dirname "$0")/.." && pwd)/data/bench/same_bits}"
for bin in "$a" "$b"; do [ -x "$bin" ] || { echo "same_bits.sh: $bin is not an executable" >&2; exit 2; }; done
[ -f "$spec" ] || { echo "same_bits.sh: no spec $spec" >&2; exit 2; }
command -v python3 >/dev/null || { echo "same_bits.sh: python3 is needed" >&2; exit 2; }
rm -rf "$out/a" "$out/b"
mkdir -p "$out"
for side in a b; do
  bin="$a"; [ "$side" = a ] || bin="$b"
  t0=$(date +%s.%N)
  "$bin" run "$spec" --out "$out/$side" --threads "$threads" --checkpoint-every 0 \
    > "$out/$side.ndjson" 2> "$out/$side.log" || { echo "same_bits.sh: $bin failed (see $out/$side.log)" >&2; exit 2; }
  t1=$(date +%s.%N)
  echo "$t0 $t1" > "$out/$side.time"
  echo "$side: $("$bin" version 2>/dev/null | head -n 1): $(python3 -c "print('%.2f' % ($t1 - $t0))") s wall"
done
python3 - "$out" "${IGNORE:-}" <<'PY'
import json, sys
out = sys.argv[1]
extra = {k.strip() for k in sys.argv[2].split(",") if k.strip()}
# Fields that measure the machine or name the build, not the simulation.
VOLATILE = {"wall_time_s", "steps_per_second", "eta_seconds", "active_contacts_per_second",
            "ns_per_active_contact_step", "engine", "engine_version", "threads", "profile",
            "result_files_s", "elapsed_s"} | extra
def records(side):
    recs = []
    for line in open(f"{out}/{side}.ndjson"):
        r = json.loads(line)
        if r.get("type") in ("progress", "checkpoint"):
            continue
        recs.append({k: v for k, v in r.items() if k not in VOLATILE and not k.startswith("time_in_")})
    return recs
A, B = records("a"), records("b")
ta = [float(x) for x in open(f"{out}/a.time").read().split()]
tb = [float(x) for x in open(f"{out}/b.time").read().split()]
ratio = (ta[1] - ta[0]) / (tb[1] - tb[0])
diffs = 0
for i, (x, y) in enumerate(zip(A, B)):
    if x != y:
        diffs += 1
        if diffs <= 5:
            keys = sorted(k for k in set(x) | set(y) if x.get(k) != y.get(k))
            print(f"record {i} ({x.get('type')}, step {x.get('step')}) differs in: "
                  + ", ".join(f"{k}: {x.get(k)!r} vs {y.get(k)!r}" for k in keys[:6]))
if len(A) != len(B):
    print(f"record counts differ: {len(A)} vs {len(B)}")
    diffs += 1
print(f"{len(A)} records compared: " + ("the same bits" if diffs == 0 else f"{diffs} differ")
      + f"; wall time a / b = {ratio:.3f}")
sys.exit(0 if diffs == 0 else 1)
PY
