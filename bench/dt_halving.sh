#!/usr/bin/env bash
# Does the adaptive time step change results? (issue 4: "stress-strain within 2 %,
# breakage within 0.02 when dt is halved"). Not a test: minutes.
#
# One sample (40 shells in an 8 cm mould, seed 7, deposited once), compressed
# twice from the same file: time.dt_fraction 0.4 (the default) and 0.2 (every step
# half as long). Prints both summaries and the largest differences over the
# strain grid eps_a = 0.02, 0.04, ..., MAX: the axial stress (relative to the
# stress of the default run at that strain, for strains where it is above 1 % of
# its final value) and the broken-cluster fraction (absolute).
#
# Environment: VELOCITY (plate, m/s; default 0.5: 10x the paper's, so that the
# pair of runs takes minutes), MAX (max strain, default 0.6), THREADS (default 1),
# EXTRA (a JSON object merged into the oedometer specs, e.g.
# '{"contact":{"max_overlap":1.6}}'; default that, see bench/oedometer_smoke.sh).
# Usage: bench/dt_halving.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="${2:-data/bench/dt_halving}"
dem="$build/bin/dem"
[ -x "$dem" ] || { echo "build first: scripts/test.sh or cmake --build $build" >&2; exit 2; }
command -v python3 >/dev/null || { echo "python3 is needed to compare the runs" >&2; exit 2; }
mkdir -p "$out"
velocity="${VELOCITY:-0.5}"
max="${MAX:-0.6}"
extra="${EXTRA:-{\"contact\":{\"max_overlap\":1.6}}}"
threads="${THREADS:-1}"

if [ ! -f "$out/deposition/result.h5" ]; then
  echo '{"kind":"deposition","seed":7,"deposition":{"clusters":40,"mould_diameter":0.08,"max_time":1.5,"rest_kinetic_energy":1e-4}}' > "$out/deposition.json"
  "$dem" run "$out/deposition.json" --out "$out/deposition" --threads "$threads" > "$out/deposition.ndjson"
fi
for f in 0.4 0.2; do
  python3 - "$out" "$f" "$velocity" "$max" "$extra" > "$out/oedometer_$f.json" <<'PY'
import json, sys
out, f, v, mx, extra = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), json.loads(sys.argv[5])
spec = {"kind": "oedometer", "time": {"dt_fraction": f},
        "oedometer": {"sample": {"file": out + "/deposition/result.h5"}, "plate_velocity": v, "max_strain": mx},
        "output": {"history_every": 1e-4 * 0.5 / v}}
def merge(a, b):
    for k, x in b.items():
        if isinstance(x, dict) and isinstance(a.get(k), dict): merge(a[k], x)
        else: a[k] = x
merge(spec, extra)
print(json.dumps(spec))
PY
  start=$(date +%s)
  "$dem" run "$out/oedometer_$f.json" --out "$out/oedometer_$f" --threads "$threads" > "$out/oedometer_$f.ndjson" 2> "$out/oedometer_$f.log" || echo "dt_fraction $f: run failed (see $out/oedometer_$f.log)"
  echo "dt_fraction $f: $(( $(date +%s) - start )) s wall"
done
python3 - "$out" "$max" <<'PY'
import json, sys
out, mx = sys.argv[1], float(sys.argv[2])
def load(f):
    rows, summary = [], None
    for line in open(f"{out}/oedometer_{f}.ndjson"):
        r = json.loads(line)
        if r["type"] == "history": rows.append(r)
        elif r["type"] == "summary": summary = r
    return rows, summary
def at(rows, key, eps):  # linear interpolation in axial_strain
    for a, b in zip(rows, rows[1:]):
        if a["axial_strain"] <= eps <= b["axial_strain"]:
            t = 0 if b["axial_strain"] == a["axial_strain"] else (eps - a["axial_strain"]) / (b["axial_strain"] - a["axial_strain"])
            return a[key] + t * (b[key] - a[key])
    return None
ref, sref = load("0.4")
half, shalf = load("0.2")
for name, s in (("0.4", sref), ("0.2", shalf)):
    if s: print(f"dt_fraction {name}: steps {s['steps']}, mean dt {s['dt']:.4g} s [{s['dt_min']:.3g}, {s['dt_max']:.3g}], "
                f"{s['wall_time_s']:.0f} s, breakage rate {s.get('breakage_rate')}, final stress {s.get('final_stress'):.4g} Pa at eps {s.get('final_strain'):.3f}")
final = ref[-1]["axial_stress"]
worst_s, worst_d, n = 0.0, 0.0, 0
k = 1
while 0.02 * k <= mx + 1e-9:
    e = 0.02 * k
    k += 1
    a, b = at(ref, "axial_stress", e), at(half, "axial_stress", e)
    da, db = at(ref, "clusters_broken_fraction", e), at(half, "clusters_broken_fraction", e)
    if None in (a, b, da, db): continue
    n += 1
    if abs(a) > 0.01 * abs(final): worst_s = max(worst_s, abs(b - a) / abs(a))
    worst_d = max(worst_d, abs(db - da))
    print(f"eps {e:.2f}: stress {a:.4g} / {b:.4g} Pa, broken clusters {da:.4f} / {db:.4f}")
print(f"largest relative stress difference {worst_s:.4f}, largest breakage difference {worst_d:.4f} over {n} strains")
PY
