#!/usr/bin/env bash
# Runs one libFuzzer harness for a fixed budget on its corpus in the repo
# (tests/fuzz/corpus/NAME, read only: new inputs go to a temporary folder) and
# prints libFuzzer's final statistics (executions, executions per second). A crash,
# leak, timeout or out-of-memory fails it; the input is kept in DIR/artifacts/.
#   tests/fuzz/run.sh SOURCE_DIR BUILD_DIR NAME SECONDS      (e.g. spec 20)
# By hand, for longer: tests/fuzz/run.sh . build/fuzz http 600
set -euo pipefail
src=$1 dir=$2 name=$3 secs=$4
bin="$dir/fuzz_$name"
if [[ ! -x $bin ]]; then
  echo "fuzz: SKIP: $bin is not built (the fuzz_build fixture needs clang)"
  exit 77
fi
# In memory when it can be: the harnesses write a SQLite store (an fsync per commit).
shm=/dev/shm
[[ -d $shm && -w $shm ]] || shm=${TMPDIR:-/tmp}
work=$(mktemp -d "$shm/tube-fuzz-$name.XXXXXX")
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/corpus" "$dir/artifacts"
dict=()
[[ -f $src/tests/fuzz/$name.dict ]] && dict=(-dict="$src/tests/fuzz/$name.dict")
status=0
TMPDIR=$work "$bin" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 -max_len=8192 \
  -print_final_stats=1 -artifact_prefix="$dir/artifacts/$name-" "${dict[@]}" \
  "$work/corpus" "$src/tests/fuzz/corpus/$name" >"$work/log" 2>&1 || status=$?
grep -E "^(stat::|INFO: Loaded|#[0-9]+ *DONE)|ERROR|SUMMARY|Test unit written" "$work/log" || true
if [[ $status -ne 0 ]]; then
  echo "--- fuzz_$name failed (exit $status); the log's end: ---"
  tail -60 "$work/log"
fi
exit $status
