#!/usr/bin/env bash
# demctl watch and submit --wait across an ordinary restart of the server: they keep
# trying (with growing pauses, saying so on stderr) and end with the run's own result,
# exit 0, where they gave up with exit 7 after five one-second retries before.
# Usage: tests/curl/restart.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"
start_server --workers 1
export TUBE_PORT=$port  # the restart comes back on the same port
export PATH="$bin:$PATH"

# A radial run of a few seconds, a plate 2.5 x slower than the default.
echo '{"kind": "radial", "name": "across a restart", "threads": 1, "radial": {"plate_velocity": 0.004}}' >"$work/spec.json"
id=$(demctl submit "$work/spec.json") || fail "submit"
wait_for_state "$id" running 60

timeout 300 demctl watch "$id" >"$work/watch.out" 2>"$work/watch.err" &  # the default: 300 s of retries
watch_pid=$!
timeout 300 demctl submit "$work/spec.json" --wait --retry-for 120 >"$work/wait.out" 2>"$work/wait.err" &
wait_pid=$!
sleep 1

stop_server
sleep 8  # longer than the five one-second retries that were all there was
kill -0 "$watch_pid" 2>/dev/null || fail "demctl watch gave up while the server was away: $(cat "$work/watch.err")"
start_server --workers 1

rc=0; wait "$watch_pid" || rc=$?
[[ $rc == 0 ]] || fail "demctl watch exited $rc across the restart: $(cat "$work/watch.err")"
grep -q "state succeeded" "$work/watch.out" || fail "watch did not print the success: $(cat "$work/watch.out")"
grep -q "lost the server" "$work/watch.err" || fail "watch did not say the server was away: $(cat "$work/watch.err")"
grep -q "retrying for up to 300 s" "$work/watch.err" || fail "watch did not say how long it tries"
grep -q "the server is back" "$work/watch.err" || fail "watch did not say the server came back"
rc=0; wait "$wait_pid" || rc=$?
[[ $rc == 0 ]] || fail "demctl submit --wait exited $rc across the restart: $(cat "$work/wait.err")"

# Giving up still happens, after --retry-for (here 2 s) of a server that stays away.
stop_server
rc=0; TUBE_RETRY_FOR=2 timeout 60 demctl watch "$id" >/dev/null 2>"$work/gone.err" || rc=$?
# (a finished run ends watch at once; so does an unreachable server at the first contact)
[[ $rc == 7 ]] || fail "demctl watch with the server gone exited $rc, not 7: $(cat "$work/gone.err")"
