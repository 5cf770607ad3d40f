#!/usr/bin/env bash
# The README's campaign walk-through against a real dem-server, with curl and with
# demctl: a friction sweep of depositions with 3 seeds (POST /campaigns, its members in
# /runs, table as JSON and CSV, stats, history), a deposition-then-oedometer chain
# followed by `demctl campaign submit --wait`, the 422 pointer of a bad campaign, cancel
# and delete. Usage: tests/curl/campaign.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"
start_server --workers 2 --max-threads 1
export PATH="$bin:$PATH"

curl -sS --max-time 10 "$server/openapi.json" |
  jq -e '[.paths | has("/campaigns", "/campaigns/{id}", "/campaigns/{id}/table", "/campaigns/{id}/stats",
                     "/campaigns/{id}/history", "/campaigns/{id}/cancel")] | all' >/dev/null ||
  fail "/openapi.json lacks a campaign route"

# --- submit: 201, Location, 6 members (2 frictions x 3 seeds) ---
curl -sS --max-time 30 -D "$work/headers" -X POST -H 'Content-Type: application/json' \
  --data @"$specs/campaign.json" "$server/campaigns" >"$work/campaign.json"
grep -q '^HTTP/1.1 201' "$work/headers" || fail "POST /campaigns did not answer 201: $(head -1 "$work/headers")"
id=$(jq -r .id "$work/campaign.json")
[[ "$id" =~ ^[0-9a-f]{32}$ ]] || fail "POST /campaigns gave no id: $(cat "$work/campaign.json")"
grep -qi "^location: /campaigns/$id" "$work/headers" || fail "no Location: /campaigns/$id header"
jq -e '.members_total == 6 and (.members | map(.seed)) == [1, 2, 3, 1, 2, 3]
       and (.members | map(.point["/deposition/friction"])) == [0.04, 0.04, 0.04, 0.3, 0.3, 0.3]' \
  "$work/campaign.json" >/dev/null || fail "the members are not 2 frictions x 3 seeds: $(jq -c '.members' "$work/campaign.json")"

# --- follow it; its members are runs ---
deadline=$((SECONDS + 100))
until [[ "$(curl -sS --max-time 5 "$server/campaigns/$id" | jq -r '.finished == .members_total')" == true ]]; do
  ((SECONDS < deadline)) || fail "the campaign did not end: $(curl -sS "$server/campaigns/$id" | jq -c .counts)"
  sleep 0.5
done
curl -sS --max-time 10 "$server/campaigns/$id" | jq -e '.state == "succeeded" and .counts.succeeded == 6 and .progress == 1' \
  >/dev/null || fail "the campaign did not succeed: $(curl -sS "$server/campaigns/$id" | jq -c '{state, counts}')"
curl -sS --max-time 10 "$server/runs?kind=deposition" | jq -e --arg id "$id" \
  '(.runs | length) == 6 and (.runs | all(.campaign.id == $id))' >/dev/null || fail "GET /runs does not show the members"
curl -sS --max-time 10 "$server/campaigns" | jq -e --arg id "$id" '.campaigns[0].id == $id' >/dev/null ||
  fail "GET /campaigns does not list it"

# --- table (JSON, CSV with columns), stats, history ---
curl -sS --max-time 10 "$server/campaigns/$id/table" | jq -e '(.rows | length) == 6 and (.columns | index("number_density"))' \
  >/dev/null || fail "the table has not 6 rows with number_density"
curl -sS --max-time 10 "$server/campaigns/$id/table?format=csv&columns=id,/deposition/friction,seed,number_density" \
  >"$work/table.csv"
[[ "$(head -1 "$work/table.csv")" == "id,/deposition/friction,seed,number_density" ]] ||
  fail "CSV header: $(head -1 "$work/table.csv")"
(($(wc -l <"$work/table.csv") == 7)) || fail "the CSV has not 6 rows"
curl -sS --max-time 10 "$server/campaigns/$id/stats" >"$work/stats.json"
jq -e '(.groups | length) == 2 and (.groups | all(.succeeded == 3 and .fields.number_density.count == 3
        and .fields.number_density.std > 0))' "$work/stats.json" >/dev/null ||
  fail "stats: not 2 points of 3 succeeded seeds with a spread: $(jq -c '.groups[] | {point, succeeded}' "$work/stats.json")"
# The mean is the mean of the table's values (awk here, the server's own sum there).
want=$(awk -F, 'NR > 1 && $2 == 0.04 { s += $4; n++ } END { printf "%.6e", s / n }' "$work/table.csv")
got=$(jq -r '.groups[0].fields.number_density.mean' "$work/stats.json" | awk '{ printf "%.6e", $1 }')
[[ "$want" == "$got" ]] || fail "stats mean $got is not the table's mean $want"
curl -sS --max-time 10 "$server/campaigns/$id/history?column=packing_height&x=time&points=21" |
  jq -e '(.x_values | length) == 21 and (.groups | length) == 2 and (.groups[0].members | length) == 3
         and (.groups[0].count[0] == 3)' >/dev/null || fail "history: not 21 grid points of 2 groups of 3 members"

# --- errors ---
http POST /campaigns -H 'Content-Type: application/json' --data @"$specs/campaign_invalid.json"
expect_status 422 "a campaign with a pointer to no property"
jq -e '.errors[0].pointer == "/vary/0/pointer"' <<<"$body" >/dev/null || fail "no /vary/0/pointer in $body"
http GET /campaigns/0123456789abcdef0123456789abcdef
expect_status 404 "an unknown campaign"
http POST "/campaigns/$id/cancel"
expect_status 409 "cancel of a finished campaign"

# --- demctl: a chain (a deposition, then an oedometer on it) to its end ---
demctl campaign submit "$specs/campaign_chain.json" --wait >"$work/chain.id" 2>"$work/chain.err" ||
  fail "demctl campaign submit --wait: $(cat "$work/chain.err")"
chain=$(cat "$work/chain.id")
grep -q "campaign $chain .*succeeded 2/2" "$work/chain.err" || fail "no final progress line: $(cat "$work/chain.err")"
demctl campaign show "$chain" | jq -e '.members[1].stage == "then" and .members[1].sample_run == .members[0].id' >/dev/null ||
  fail "the second member is not an oedometer on the first"
demctl campaign list >"$work/list.txt"
grep -q "^$chain  depositions, then oedometers  succeeded  2 " "$work/list.txt" || fail "campaign list: $(cat "$work/list.txt")"
demctl campaign stats "$id" --fields number_density >"$work/stats.txt"
grep -q '^base deposition deposition/friction=0.04: 3 succeeded' "$work/stats.txt" && grep -q '^  number_density  3  ' "$work/stats.txt" ||
  fail "campaign stats: $(cat "$work/stats.txt")"
demctl campaign table "$id" --csv --columns id,seed >"$work/t.csv"
[[ "$(head -1 "$work/t.csv")" == "id,seed" && "$(wc -l <"$work/t.csv")" == 7 ]] || fail "campaign table --csv: $(cat "$work/t.csv")"
rc=0
demctl campaign submit "$specs/campaign_invalid.json" 2>"$work/err" || rc=$?
[[ $rc == 3 ]] && grep -q '/vary/0/pointer' "$work/err" || fail "an invalid campaign: exit $rc, $(cat "$work/err")"

# --- cancel and delete ---
slow=$(jq -n --slurpfile r "$specs/radial_slow.json" '{name: "to cancel", base: $r[0], seeds: 3}' |
  demctl campaign submit - 2>/dev/null)
demctl campaign cancel "$slow" >"$work/out" || fail "demctl campaign cancel"
deadline=$((SECONDS + 30))
until [[ "$(curl -sS --max-time 5 "$server/campaigns/$slow" | jq -r .state)" == canceled ]]; do
  ((SECONDS < deadline)) || fail "the canceled campaign did not end canceled"
  sleep 0.3
done
first=$(curl -sS --max-time 5 "$server/campaigns/$slow" | jq -r '.members[0].id')
demctl campaign delete "$slow" 2>/dev/null || fail "demctl campaign delete"
http GET "/campaigns/$slow"
expect_status 404 "a deleted campaign"
http GET "/runs/$first"
expect_status 404 "a deleted campaign's member"
http DELETE "/campaigns/$id"
expect_status 204 "delete of the finished sweep"
# Only the chain's two members have folders left.
[[ "$(ls "$work/data/runs" | sort)" == "$(demctl campaign show "$chain" | jq -r '.members[].id' | sort)" ]] ||
  fail "the deleted members' folders are still there: $(ls "$work/data/runs")"
