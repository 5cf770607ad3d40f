#!/usr/bin/env bash
# The README's demctl walk-through against a real dem-server: submit --wait, list,
# show, history --csv --columns, download, log, watch, and the exit codes scripts rely
# on (1 failed/canceled, 2 usage, 3 invalid spec, 4 not found, 6 conflict, 7 unreachable).
# Usage: tests/curl/demctl.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"
start_server --workers 1
export PATH="$bin:$PATH"  # demctl as the README calls it; TUBE_SERVER is set by start_server

# expect_rc CODE COMMAND...: runs COMMAND (stdout to $work/out, stderr to $work/err).
expect_rc() {
  local want=$1 rc=0
  shift
  timeout 60 "$@" >"$work/out" 2>"$work/err" || rc=$?
  [[ $rc == "$want" ]] || fail "'$*' exited $rc, not $want: $(cat "$work/err")"
}

demctl health >/dev/null || fail "demctl health"
demctl info | jq -e '.run_kinds | index("radial")' >/dev/null || fail "demctl info has no radial kind"
demctl schema radial | jq -e '.properties.radial' >/dev/null || fail "demctl schema radial"

# submit --wait: the id on stdout, the progress on stderr, exit 0 when it succeeded
expect_rc 0 demctl submit "$specs/radial.json" --wait
id=$(cat "$work/out")
[[ "$id" =~ ^[0-9a-f]{32}$ ]] || fail "submit --wait printed '$id', not a run id"
grep -q 'succeeded' "$work/err" || fail "no progress line with 'succeeded' on stderr: $(cat "$work/err")"

# (outputs go to files before grep: `grep -q` quitting early would break the pipe under pipefail)
demctl list --state succeeded >"$work/list.txt"
grep -q "^$id  radial  succeeded  100.0%" "$work/list.txt" || fail "demctl list does not show $id: $(cat "$work/list.txt")"
demctl list --json | jq -e --arg id "$id" '.runs[0].id == $id' >/dev/null || fail "demctl list --json"
demctl show "$id" | jq -e '.state == "succeeded" and .summary.peak_force > 0' >/dev/null || fail "demctl show"

demctl history "$id" --csv --columns step,plate_displacement,plate_force >"$work/h.csv"
[[ "$(head -1 "$work/h.csv")" == "step [-],plate_displacement [m],plate_force [N]" ]] || fail "history CSV header: $(head -1 "$work/h.csv")"
(($(wc -l <"$work/h.csv") > 10)) || fail "history CSV has too few rows"
demctl history "$id" | jq -e '.rows | length > 10' >/dev/null || fail "demctl history (JSON)"

(cd "$work" && demctl download "$id" 2>/dev/null) || fail "demctl download"
[[ "$(head -c 4 "$work/$id.h5" | od -An -tx1 | tr -d ' \n')" == "89484446" ]] || fail "$id.h5 is not HDF5"
demctl download "$id" -o "$work/copy.h5" 2>/dev/null && cmp -s "$work/$id.h5" "$work/copy.h5" || fail "download -o"
demctl download "$id" -o "$work/pair.h5" --xdmf 2>/dev/null || fail "download --xdmf"
grep -q '>pair.h5:/' "$work/pair.xdmf" && ! grep -q ">$id.h5:/" "$work/pair.xdmf" ||
  fail "download --xdmf: the references do not name pair.h5"
compgen -G "$work/*.part-*" >/dev/null && fail "a download left its temporary file"
demctl log "$id" >"$work/run.log"
grep -q 'radial' "$work/run.log" || fail "demctl log"
expect_rc 0 demctl watch "$id"
[[ "$(tail -1 "$work/out")" == "state succeeded" ]] || fail "watch of a finished run: $(cat "$work/out")"

# exit codes
expect_rc 4 demctl show 0123456789abcdef0123456789abcdef
grep -q 'Not Found (HTTP 404)' "$work/err" || fail "the 404 message: $(cat "$work/err")"
expect_rc 4 demctl download 0123456789abcdef0123456789abcdef -o "$work/none.h5"
[[ ! -e "$work/none.h5" ]] || fail "a failed download left a file"
expect_rc 6 demctl cancel "$id"
expect_rc 3 demctl submit "$specs/invalid.json"
grep -q '/contact/kn: must be > 0' "$work/err" || fail "the 422 pointer is not printed: $(cat "$work/err")"
echo '{"kind": radial}' >"$work/broken.json"
expect_rc 3 demctl submit "$work/broken.json"
grep -q "broken.json is not JSON" "$work/err" || fail "a non-JSON file is not named: $(cat "$work/err")"
expect_rc 2 demctl submit
expect_rc 2 demctl list --state done
expect_rc 7 demctl --server http://127.0.0.1:1 health

# a run canceled while demctl waits for it: exit 1
expect_rc 0 demctl submit "$specs/radial_slow.json"
slow=$(cat "$work/out")
wait_for_state "$slow" running 30
(sleep 1 && demctl cancel "$slow" >/dev/null) &
canceler=$!
expect_rc 1 demctl watch "$slow"
grep -q "was canceled" "$work/err" || fail "watch of a canceled run: $(cat "$work/err")"
wait "$canceler" || fail "demctl cancel of the running run"
expect_rc 0 demctl delete "$slow"
expect_rc 4 demctl show "$slow"
