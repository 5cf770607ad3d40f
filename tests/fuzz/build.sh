#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz/CMakeLists.txt) with clang into DIR:
# the ctest fixture fuzz_build. Exit 77 (skipped) without clang.
#   tests/fuzz/build.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=$1 dir=$2
if ! command -v clang++ >/dev/null 2>&1; then
  echo "fuzz: SKIP: no clang++ (scripts/deps.sh installs clang and libclang-rt-dev)"
  exit 77
fi
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$src/tests/fuzz" -B "$dir" -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" >/dev/null
cmake --build "$dir" -j "${TUBE_FUZZ_JOBS:-2}"
