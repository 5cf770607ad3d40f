#!/usr/bin/env bash
# Runs contact_bench N times (default 5) and prints every run's figures plus the
# best per thread count: the machine is shared and noisy, so the best of several
# runs is the figure closest to what the code costs; the speed-up is taken within
# each run (a ratio in one run), and its median is printed.
# Usage: bench/contact_bench.sh [RUNS] [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
build="${2:-build}"
bin="$build/bin/contact_bench"
[ -x "$bin" ] || { echo "build first: scripts/test.sh or cmake --build $build" >&2; exit 2; }
out="$(mktemp)"
for i in $(seq "$runs"); do "$bin" --steps 1500 | tee -a "$out" | grep -E "^(threads|speed|bit)"; done
echo "--- best of $runs runs"
for t in 1 2; do
  grep "^threads $t:" "$out" | sed -E 's/.* ([0-9.]+) ns per active.*/\1/' | sort -g | head -1 |
    xargs printf "threads %s: best %s ns per active interaction per step\n" "$t"
done
grep "^speed-up" "$out" | sed -E 's/speed-up 1 -> 2 threads: ([0-9.]+);.*/\1/' | sort -g |
  awk '{a[NR]=$1} END {printf "speed-up 1 -> 2 threads: median %s (min %s, max %s)\n", a[int((NR+1)/2)], a[1], a[NR]}'
head -5 "$out" | grep -E "^(contact_bench|after|  )"
rm -f "$out"
