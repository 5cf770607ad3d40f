#!/usr/bin/env bash
# A small full-strain oedometer (not a test: minutes): 40 shells deposited in an
# 8 cm mould (seed 7), then compressed at 0.5 m/s (10x the paper's speed) to
# eps_a = 0.6. Prints the deposition and oedometer summaries, or the failure.
# 2026-12-14: the deposition settles in 0.48 s simulated (132 s wall, 1 thread,
# n = 122,645 /m^3, e = 3.58, e* = 1.11). With the default overlap monitor
# (contact.max_overlap = 1) the compression stopped at eps_a = 0.55: an
# edge-edge contact between two fragments in a force chain of this small,
# fast-loaded sample reached 0.500095 mm (= r); the stress swings between 0.07
# and 4.3 MPa there. With max_overlap = 1.6 (below) it reaches eps_a = 0.6 in
# 207 s: breakage rate 2.07 on [0.15, 0.40] (the paper: 2), 87.5 % of the
# clusters broken, e* equal to Eq. 3.3 to 4e-15.
# Usage: bench/oedometer_smoke.sh [BUILD_DIR] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
out="${2:-data/bench/oedometer_smoke}"
dem="$build/bin/dem"
[ -x "$dem" ] || { echo "build first: scripts/test.sh or cmake --build $build" >&2; exit 2; }
mkdir -p "$out"
cat > "$out/deposition.json" <<JSON
{"kind":"deposition","seed":7,"deposition":{"clusters":40,"mould_diameter":0.08,"max_time":1.5,"rest_kinetic_energy":1e-4}}
JSON
cat > "$out/oedometer.json" <<JSON
{"kind":"oedometer","contact":{"max_overlap":1.6},"oedometer":{"sample":{"file":"$out/deposition/result.h5"},"plate_velocity":0.5,"max_strain":0.6},"output":{"history_every":2e-4}}
JSON
"$dem" run "$out/deposition.json" --out "$out/deposition" --threads "${THREADS:-1}" > "$out/deposition.ndjson"
tail -1 "$out/deposition.ndjson"
"$dem" run "$out/oedometer.json" --out "$out/oedometer" --threads "${THREADS:-1}" > "$out/oedometer.ndjson" || true
tail -1 "$out/oedometer.ndjson"
