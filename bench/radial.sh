#!/usr/bin/env bash
# Radial compression of one shell (paper section 2.2, Fig. 4): the default run and
# its sensitivity to what the paper leaves open. Prints one line per variant:
# rupture (peak) force, plate displacement at the peak, initial stiffness,
# fragments, steps and wall time.
#   default          {"kind": "radial"}
#   dt/2             every (adaptive) step half as long: time.dt_fraction 0.2
#   fixed-dt         one step for the whole run, from the bound for any contacts
#   sector           the middle of a sector under the plates (not a cut plane)
#   zeta=0|0.3       normal damping ratio of contacts and bonds
#   alpha=0|0.3      Cundall numerical damping
#   undamped         both 0
#   threads 1|2      wall time of the default run
# Usage: bench/radial.sh [BUILD_DIR]   (needs python3 to read the summaries)
set -euo pipefail
cd "$(dirname "$0")/.."
build="${1:-build}"
dem="$build/bin/dem"
[ -x "$dem" ] || { echo "build first: scripts/test.sh or cmake --build $build" >&2; exit 2; }
command -v python3 >/dev/null || { echo "python3 is needed to read the summaries" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

run() {  # name, threads, spec JSON
  echo "$3" > "$work/spec.json"
  "$dem" run "$work/spec.json" --out "$work/out" --threads "$2" 2>/dev/null | tail -1 |
    python3 -c '
import json, sys
s = json.loads(sys.stdin.read())
print("%-14s peak %7.2f N at %.4f mm, stiffness %.4g N/m, fragments %s %s, %6d steps, dt %.3g s, %5.2f s wall, %d thread(s)" % (
    sys.argv[1], s["peak_force"], s["displacement_at_peak"] * 1e3, s["initial_stiffness"],
    s["fragments"], s["fragment_sizes"], s["steps"], s["dt"], s["wall_time_s"], s["threads"]))
print(s["dt"], file=open(sys.argv[2], "w"))' "$1" "$work/dt"
}

run default 1 '{"kind":"radial"}'
run default 2 '{"kind":"radial"}'
run "dt/2" 1 '{"kind":"radial","time":{"dt_fraction":0.2}}'
run fixed-dt 1 '{"kind":"radial","time":{"adaptive":false}}'
run sector 1 '{"kind":"radial","radial":{"orientation":"sector_under_plates"}}'
run "zeta=0" 1 '{"kind":"radial","contact":{"normal_damping":0}}'
run "zeta=0.3" 1 '{"kind":"radial","contact":{"normal_damping":0.3}}'
run "alpha=0" 1 '{"kind":"radial","time":{"numerical_damping":0}}'
run "alpha=0.3" 1 '{"kind":"radial","time":{"numerical_damping":0.3}}'
run undamped 1 '{"kind":"radial","contact":{"normal_damping":0},"time":{"numerical_damping":0}}'
