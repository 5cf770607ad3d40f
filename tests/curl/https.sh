#!/usr/bin/env bash
# The README's curl walk-through over HTTPS (README, "A shared lab server"): a
# certificate made with openssl as the README says, dem-server --tls-cert/--tls-key
# and a token, then curl --cacert and demctl --cacert: the service, a radial run to
# success, its history, result file and log; plain HTTP to the HTTPS port is told to
# use https://, and a client that does not trust the certificate is refused.
# Usage: tests/curl/https.sh BUILD/bin
source "$(dirname "$0")/lib/server.bash" "$1"
command -v openssl >/dev/null || fail "'openssl' is not installed (Debian: apt-get install openssl)"

# The README's command: a self-signed certificate for this host's names, 365 days.
openssl req -x509 -newkey rsa:2048 -nodes -days 365 -subj "/CN=localhost" \
  -addext "subjectAltName=DNS:localhost,IP:127.0.0.1" \
  -keyout "$work/key.pem" -out "$work/cert.pem" 2>"$work/openssl.log" || fail "openssl req: $(cat "$work/openssl.log")"
chmod 600 "$work/key.pem"

alice=$("$bin/dem-server" token add alice --data "$work/data" 2>>"$work/server.log") || fail "token add"
export CURL_CA_BUNDLE="$work/cert.pem"  # curl --cacert, for every call of the helpers too
TUBE_SCHEME=https start_server --tls-cert "$work/cert.pem" --tls-key "$work/key.pem" --workers 1
[[ "$server" == https://* ]] || fail "the server is not https: $server"
grep -q "listening on https://127.0.0.1:$port" "$work/server.log" || fail "the log does not say https"
auth=(-H "Authorization: Bearer $alice")

http GET /health
expect_status 200 "GET /health over https"
http GET /service-info "${auth[@]}"
expect_status 200 "GET /service-info over https"
jq -e '.caller.owner == "alice"' <<<"$body" >/dev/null || fail "service-info: $body"

id=$(curl -sS --max-time 30 -X POST "${auth[@]}" -H 'Content-Type: application/json' --data @"$specs/radial.json" \
  "$server/runs" | jq -r .id)
[[ "$id" =~ ^[0-9a-f]{32}$ ]] || fail "the run was not accepted over https"
deadline=$((SECONDS + 60))
while state=$(curl -sS --max-time 5 "${auth[@]}" "$server/runs/$id" | jq -r .state); [[ "$state" != succeeded ]]; do
  [[ "$state" == failed || "$state" == canceled ]] && fail "run $id ended $state"
  ((SECONDS < deadline)) || fail "run $id did not succeed within 60 s"
  sleep 0.2
done
curl -sS --max-time 30 "${auth[@]}" "$server/runs/$id/history?format=csv&columns=step,plate_displacement,plate_force" \
  >"$work/radial.csv" || fail "history over https"
[[ "$(head -1 "$work/radial.csv")" == "step,plate_displacement,plate_force" ]] || fail "CSV header: $(head -1 "$work/radial.csv")"
curl -sS --max-time 30 "${auth[@]}" -o "$work/radial.h5" "$server/runs/$id/result.h5" || fail "result.h5 over https"
[[ "$(head -c 4 "$work/radial.h5" | od -An -c | tr -d ' ')" == "211HDF" ]] || fail "result.h5 is not HDF5"
http GET "/runs/$id/log" "${auth[@]}"
expect_status 200 "the run's log over https"
# SSE over TLS: the finished run's stream is its final state.
curl -sS -N --max-time 10 "${auth[@]}" "$server/runs/$id/events" >"$work/events.txt" || true
grep -q '"state":"succeeded"' "$work/events.txt" || fail "events over https: $(cat "$work/events.txt")"

# Plain HTTP to the HTTPS port: a clear 400, in plain HTTP.
code=$(curl -sS --max-time 10 -o "$work/plain.json" -w '%{http_code}' "http://127.0.0.1:$port/health") ||
  fail "plain http to the https port got no answer"
[[ "$code" == 400 ]] || fail "plain http to the https port: HTTP $code"
grep -q "speaks HTTPS only" "$work/plain.json" || fail "plain http answer: $(cat "$work/plain.json")"
# A client without the certificate is refused (curl: 60, certificate problem).
rc=0; CURL_CA_BUNDLE=/nonexistent curl -sS --max-time 10 -o /dev/null --cacert /etc/ssl/certs/ca-certificates.crt \
  "$server/health" 2>/dev/null || rc=$?
[[ $rc == 60 || $rc == 77 ]] || fail "curl without the certificate exited $rc, not 60 (certificate not trusted)"

# demctl over https: --cacert (or TUBE_CACERT), the token as ever.
export TUBE_TOKEN=$alice
"$bin/demctl" --cacert "$work/cert.pem" show "$id" | jq -e '.state == "succeeded"' >/dev/null ||
  fail "demctl --cacert show"
TUBE_CACERT="$work/cert.pem" timeout 60 "$bin/demctl" submit "$specs/radial.json" --wait >/dev/null 2>"$work/wait.err" ||
  fail "demctl submit --wait over https: $(cat "$work/wait.err")"
rc=0; "$bin/demctl" show "$id" >/dev/null 2>"$work/untrusted.err" || rc=$?
[[ $rc == 7 ]] || fail "demctl without the certificate exited $rc, not 7"
grep -q "not trusted" "$work/untrusted.err" || fail "demctl did not say the certificate is not trusted: $(cat "$work/untrusted.err")"
