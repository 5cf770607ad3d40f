#!/usr/bin/env bash
# The README's curl walk-through on a radial run, against a real dem-server: every
# endpoint of DESIGN.md section 6, the problem+json errors, cancel and delete.
# Usage: tests/curl/radial.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"
start_server --workers 1

# --- the service ---
curl -sS --max-time 10 "$server/health" | jq -e '.status == "ok"' >/dev/null || fail "/health is not {status: ok}"
info=$(curl -sS --max-time 10 "$server/service-info")
jq -e '.version and (.run_kinds | index("radial")) and .limits and .runs' <<<"$info" >/dev/null ||
  fail "/service-info lacks version, run_kinds, limits or runs: $info"
curl -sS --max-time 10 "$server/schemas/radial" | jq -e '.properties.radial' >/dev/null ||
  fail "/schemas/radial is not the radial JSON Schema"
curl -sS --max-time 10 "$server/openapi.json" | jq -e '.paths["/runs"]' >/dev/null || fail "/openapi.json has no /runs"

# --- submit a radial run: 201, Location, id ---
curl -sS --max-time 30 -D "$work/headers" -X POST -H 'Content-Type: application/json' \
  --data @"$specs/radial.json" "$server/runs" >"$work/submit.json"
grep -q '^HTTP/1.1 201' "$work/headers" || fail "POST /runs did not answer 201: $(head -1 "$work/headers")"
id=$(jq -r .id "$work/submit.json")
[[ "$id" =~ ^[0-9a-f]{32}$ ]] || fail "POST /runs gave no run id: $(cat "$work/submit.json")"
grep -qi "^location: /runs/$id" "$work/headers" || fail "no Location: /runs/$id header"

# --- follow it ---
wait_for_state "$id" succeeded 60
run=$(curl -sS --max-time 10 "$server/runs/$id")
jq -e '.kind == "radial" and .progress == 1 and .created_at and .started_at and .finished_at
       and .spec.radial.plate_velocity == 0.2 and .summary.peak_force > 0 and .error == null' <<<"$run" >/dev/null ||
  fail "GET /runs/$id is not a finished radial run with its spec and summary: $run"
curl -sS --max-time 10 "$server/runs?state=succeeded&kind=radial" | jq -e --arg id "$id" '.runs[0].id == $id' >/dev/null ||
  fail "GET /runs?state=succeeded&kind=radial does not list $id first"

# --- history: JSON, then CSV with chosen columns ---
curl -sS --max-time 30 "$server/runs/$id/history" >"$work/history.json"
jq -e '(.columns | index("plate_force")) and (.rows | length) > 10' "$work/history.json" >/dev/null ||
  fail "history JSON has no plate_force column or too few rows"
curl -sS --max-time 30 "$server/runs/$id/history?format=csv&columns=step,plate_displacement,plate_force" >"$work/history.csv"
[[ "$(head -1 "$work/history.csv")" == "step [-],plate_displacement [m],plate_force [N]" ]] ||
  fail "CSV header is '$(head -1 "$work/history.csv")'"
# units=none: the bare names, for scripts written before the units.
[[ "$(curl -sS --max-time 30 "$server/runs/$id/history?format=csv&columns=step,plate_force&units=none" | head -1)" == "step,plate_force" ]] ||
  fail "units=none did not give the bare column names"
(($(wc -l <"$work/history.csv") > 10)) || fail "CSV has too few rows"
awk -F, 'NR > 1 && NF != 3 { exit 1 }' "$work/history.csv" || fail "a CSV row has not 3 fields"

# --- the result file, the log, the events of a finished run, the metrics ---
curl -sS --max-time 30 -o "$work/result.h5" "$server/runs/$id/result.h5"
[[ "$(head -c 8 "$work/result.h5" | od -An -tx1 | tr -d ' \n')" == "894844460d0a1a0a" ]] ||
  fail "result.h5 does not start with the HDF5 signature \\x89HDF\\r\\n\\x1a\\n"
curl -sS --max-time 10 "$server/runs/$id/log" >"$work/run.log"
[[ -s "$work/run.log" ]] || fail "the run's log is empty"
curl -sS --max-time 10 -N "$server/runs/$id/events" >"$work/events.txt" || fail "GET /runs/$id/events did not end"
grep -q '^event: state' "$work/events.txt" && grep -q '"state":"succeeded"' "$work/events.txt" ||
  fail "the events of a finished run lack its state: $(head -c 300 "$work/events.txt")"
curl -sS --max-time 10 "$server/metrics" >"$work/metrics.txt"
grep -q '^tube_runs{state="succeeded"} 1' "$work/metrics.txt" ||
  fail "/metrics does not count the succeeded run"

# --- errors: problem+json ---
http POST /runs -H 'Content-Type: application/json' --data @"$specs/invalid.json"
expect_status 422 "an invalid spec"
jq -e '.status == 422 and .title and .detail and (.errors | map(.pointer) | index("/contact/kn"))' <<<"$body" >/dev/null ||
  fail "the 422 does not point at /contact/kn: $body"
http POST /runs -H 'Content-Type: application/json' --data '{"kind": radial}'
expect_status 400 "a body that is not JSON"
http GET /runs/0123456789abcdef0123456789abcdef
expect_status 404 "an unknown run id"
jq -e '.status == 404 and .title' <<<"$body" >/dev/null || fail "the 404 is not problem+json: $body"
http POST "/runs/$id/cancel"
expect_status 409 "cancel of a finished run"

# --- cancel a running run, then delete it ---
slow=$(curl -sS --max-time 30 -X POST -H 'Content-Type: application/json' --data @"$specs/radial_slow.json" \
  "$server/runs" | jq -r .id)
wait_for_state "$slow" running 30
http POST "/runs/$slow/cancel"
[[ "$status" == 200 || "$status" == 202 ]] || fail "cancel of a running run: HTTP $status: $body"
wait_for_state "$slow" canceled 30
http DELETE "/runs/$slow"
expect_status 204 "delete of a canceled run"
http GET "/runs/$slow"
expect_status 404 "a deleted run"
