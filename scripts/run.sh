#!/usr/bin/env bash
# Builds tube-dem and runs the engine on an example spec (the REST service of
# DESIGN.md section 6 takes this place when it lands).
# Usage: scripts/run.sh [SPEC.json] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j "$(nproc)"
spec="${1:-schemas/examples/scene_two_spheres.json}"
out="${2:-data/runs/example}"
./build/bin/dem validate "$spec" >/dev/null
exec ./build/bin/dem run "$spec" --out "$out"
