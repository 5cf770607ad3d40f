#!/usr/bin/env bash
# API tokens on a shared server (README): without a token 401, each user sees only
# their own runs (another's run is a 404, never a 403: ids do not leak), an admin sees
# all; the same through demctl --token / TUBE_TOKEN (exit code 5 without one).
# Usage: tests/curl/auth.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"

token() {  # token NAME [--admin]: the new token, as `dem-server token add` prints it
  local t
  t=$("$bin/dem-server" token add "$@" --data "$work/data" 2>>"$work/server.log") ||
    fail "dem-server token add $* failed"
  [[ -n "$t" ]] || fail "dem-server token add $* printed no token"
  printf '%s' "$t"
}
alice=$(token alice)
bob=$(token bob)
admin=$(token boss --admin)
start_server --workers 1

http GET /health
expect_status 200 "/health without a token"
http GET /runs
expect_status 401 "GET /runs without a token"
jq -e '.status == 401 and .title' <<<"$body" >/dev/null || fail "the 401 is not problem+json: $body"
http GET /runs -H "Authorization: Bearer not-a-token"
expect_status 401 "GET /runs with a wrong token"

id=$(curl -sS --max-time 30 -X POST -H "Authorization: Bearer $alice" -H 'Content-Type: application/json' \
  --data @"$specs/radial.json" "$server/runs" | jq -r .id)
[[ "$id" =~ ^[0-9a-f]{32}$ ]] || fail "alice's run was not accepted"

http GET "/runs/$id" -H "Authorization: Bearer $alice"
expect_status 200 "alice reads her run"
jq -e '.owner == "alice"' <<<"$body" >/dev/null || fail "the run's owner is not alice: $body"
http GET "/runs/$id" -H "Authorization: Bearer $bob"
expect_status 404 "bob reads alice's run"
http POST "/runs/$id/cancel" -H "Authorization: Bearer $bob"
expect_status 404 "bob cancels alice's run"
curl -sS --max-time 10 -H "Authorization: Bearer $bob" "$server/runs" | jq -e '.runs | length == 0' >/dev/null ||
  fail "bob's run list is not empty"
curl -sS --max-time 10 -H "Authorization: Bearer $admin" "$server/runs" | jq -e --arg id "$id" '.runs[0].id == $id' \
  >/dev/null || fail "the admin does not see alice's run"

# demctl: --token, TUBE_TOKEN, and exit code 5 without a token
unset TUBE_TOKEN
rc=0; "$bin/demctl" list >/dev/null 2>&1 || rc=$?
[[ $rc == 5 ]] || fail "demctl list without a token exited $rc, not 5"
"$bin/demctl" --token "$alice" show "$id" | jq -e '.owner == "alice"' >/dev/null || fail "demctl --token (alice) show"
rc=0; TUBE_TOKEN=$bob "$bin/demctl" show "$id" >/dev/null 2>&1 || rc=$?
[[ $rc == 4 ]] || fail "demctl show of alice's run as bob exited $rc, not 4"
TUBE_TOKEN=$alice timeout 60 "$bin/demctl" watch "$id" >/dev/null || fail "alice's run did not succeed (demctl watch)"
