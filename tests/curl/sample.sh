#!/usr/bin/env bash
# The README's curl walk-through of the sample runs: a deposition, an oedometer on the
# deposited sample (sample.run = the deposition's id), and an oedometer that deposits
# its own sample inline. Two workers, so the inline one runs beside the deposition.
# Usage: tests/curl/sample.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"
start_server --workers 2

submit() {  # submit FILE -> prints the run id
  curl -sS --max-time 30 -X POST -H 'Content-Type: application/json' --data @"$1" "$server/runs" | jq -r .id
}

dep=$(submit "$specs/deposition.json")
[[ "$dep" =~ ^[0-9a-f]{32}$ ]] || fail "the deposition was not accepted"
inline=$(submit "$specs/oedometer_inline.json")
[[ "$inline" =~ ^[0-9a-f]{32}$ ]] || fail "the inline oedometer was not accepted"

# An oedometer on a deposition that has not succeeded yet is refused, with the pointer.
cat >"$work/oedometer.json" <<JSON
{ "kind": "oedometer", "name": "on sample $dep",
  "oedometer": { "sample": { "run": "$dep" }, "plate_velocity": 0.5, "max_strain": 0.3 },
  "output": { "history_every": 2e-4 } }
JSON
if [[ "$(curl -sS --max-time 30 "$server/runs/$dep" | jq -r .state)" != succeeded ]]; then
  http POST /runs -H 'Content-Type: application/json' --data @"$work/oedometer.json"
  expect_status 422 "an oedometer on an unfinished deposition"
  jq -e '.errors[0].pointer == "/oedometer/sample/run"' <<<"$body" >/dev/null || fail "no /oedometer/sample/run pointer: $body"
fi

wait_for_state "$dep" succeeded 90
curl -sS --max-time 10 "$server/runs/$dep" | jq -e '.summary.at_rest == true and .summary.number_density > 0' >/dev/null ||
  fail "the deposition's summary has no at_rest / number_density"
curl -sS --max-time 30 "$server/runs/$dep/history?format=csv&columns=time,packing_height,void_ratio,void_ratio_star" \
  >"$work/dep.csv"
[[ "$(head -1 "$work/dep.csv")" == "time [s],packing_height [m],void_ratio [-],void_ratio_star [-]" ]] ||
  fail "deposition history header: $(head -1 "$work/dep.csv")"

oed=$(submit "$work/oedometer.json")
[[ "$oed" =~ ^[0-9a-f]{32}$ ]] || fail "the oedometer on sample $dep was not accepted"
wait_for_state "$oed" succeeded 60
curl -sS --max-time 10 "$server/runs/$oed" | jq -e --arg dep "$dep" '.sample_run == $dep and .summary.final_strain >= 0.3' \
  >/dev/null || fail "the oedometer run does not name its sample or did not reach 30 % strain"
curl -sS --max-time 30 "$server/runs/$oed/history?format=csv&columns=axial_strain,axial_stress,void_ratio,void_ratio_star,inertial_number" \
  >"$work/oed.csv"
[[ "$(head -1 "$work/oed.csv")" == "axial_strain [-],axial_stress [Pa],void_ratio [-],void_ratio_star [-],inertial_number [-]" ]] ||
  fail "oedometer history header: $(head -1 "$work/oed.csv")"
(($(wc -l <"$work/oed.csv") > 10)) || fail "oedometer history has too few rows"

# The inline oedometer deposited its own sample in the same child process.
wait_for_state "$inline" succeeded 90
curl -sS --max-time 10 "$server/runs/$inline" | jq -e '.summary.final_strain >= 0.3' >/dev/null ||
  fail "the inline oedometer did not reach 30 % strain"
curl -sS --max-time 10 "$server/runs?kind=oedometer" | jq -e '.runs | length == 2' >/dev/null ||
  fail "GET /runs?kind=oedometer does not list both oedometer runs"
