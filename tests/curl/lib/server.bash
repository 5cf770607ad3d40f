# Shared by the tests/curl/*.sh scripts (sourced; not a test itself): start a private
# dem-server on a free loopback port with a temporary data folder, wait for it, stop it
# on exit, and small helpers that fail with a clear message.
#
# Usage in a script:  source "$(dirname "$0")/lib/server.bash" "$1"   (the bin folder)
# Environment: TUBE_ENGINE=/path/to/dem overrides the engine beside dem-server.

set -euo pipefail

bin="$(cd "${1:?usage: $0 BIN_DIR, the bin folder of a build}" && pwd)"
specs="$(cd "$(dirname "${BASH_SOURCE[0]}")/../specs" && pwd)"
test_name="$(basename "$0" .sh)"
started=$SECONDS

fail() {
  echo "FAIL [$test_name]: $*" >&2
  if [[ -n "${work:-}" && -f "$work/server.log" ]]; then
    echo "--- last lines of the dem-server log ($work/server.log) ---" >&2
    tail -n 30 "$work/server.log" >&2 || true
  fi
  exit 1
}

for tool in curl jq; do
  command -v "$tool" >/dev/null || fail "'$tool' is not installed (Debian: apt-get install $tool)"
done
for exe in dem-server dem demctl; do
  [[ -x "$bin/$exe" ]] || fail "$bin/$exe is missing: build first (cmake --build BUILD)"
done

work="$(mktemp -d "${TMPDIR:-/tmp}/tube-$test_name.XXXXXX")"
server_pid=""
cleanup() {
  local rc=$?
  if [[ -n "$server_pid" ]] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  if [[ $rc -eq 0 ]]; then
    rm -rf "$work"
    echo "PASS [$test_name] in $((SECONDS - started)) s"
  else
    echo "(kept $work for a look)" >&2
  fi
}
trap cleanup EXIT

# start_server [dem-server options...]: on a free port (a few tries: another process
# may take the port between the probe and the bind), then waits for /health (20 s).
# TUBE_PORT=N: that port (a restart); TUBE_SCHEME=https: a server given --tls-cert/
# --tls-key (curl then needs CURL_CA_BUNDLE=CERT.pem).
start_server() {
  local engine=()
  [[ -n "${TUBE_ENGINE:-}" ]] && engine=(--engine "$TUBE_ENGINE")
  for _ in 1 2 3 4 5; do
    port=${TUBE_PORT:-$((20000 + RANDOM % 40000))}
    (echo >"/dev/tcp/127.0.0.1/$port") 2>/dev/null && continue  # taken
    "$bin/dem-server" --host 127.0.0.1 --port "$port" --data "$work/data" "${engine[@]}" "$@" \
      >>"$work/server.log" 2>&1 &
    server_pid=$!
    server="${TUBE_SCHEME:-http}://127.0.0.1:$port"
    for _ in $(seq 200); do
      if ! kill -0 "$server_pid" 2>/dev/null; then
        wait "$server_pid" 2>/dev/null || true
        server_pid=""
        break  # it could not start (port taken?): try another port
      fi
      if curl -sS --max-time 2 -o /dev/null "$server/health" 2>/dev/null; then
        export TUBE_SERVER="$server"
        return 0
      fi
      sleep 0.1
    done
    [[ -n "$server_pid" ]] && fail "dem-server did not answer /health within 20 s"
  done
  fail "dem-server did not start (5 ports tried)"
}

# stop_server: SIGTERM, and waits until it is gone (its runs go back to the queue).
stop_server() {
  [[ -n "$server_pid" ]] || return 0
  kill -TERM "$server_pid" 2>/dev/null || true
  wait "$server_pid" 2>/dev/null || true
  server_pid=""
}

# http METHOD PATH [curl args...]: sets $status and $body (the body also in $work/body).
http() {
  local method=$1 path=$2
  shift 2
  status=$(curl -sS --max-time 30 -X "$method" -o "$work/body" -w '%{http_code}' "$@" "$server$path") ||
    fail "curl $method $path failed (server gone?)"
  body="$(cat "$work/body")"
}

# expect_status CODE WHAT: the last http call answered CODE.
expect_status() {
  [[ "$status" == "$1" ]] || fail "$2: expected HTTP $1, got $status: $body"
}

# wait_for_state ID STATE [SECONDS=60]: polls GET /runs/ID until STATE; fails at once
# on another final state (with the run's error) and after the timeout.
wait_for_state() {
  local id=$1 want=$2 limit=${3:-60} deadline state
  deadline=$((SECONDS + limit))
  while ((SECONDS < deadline)); do
    state=$(curl -sS --max-time 5 "$server/runs/$id" | jq -r .state) || state=""
    [[ "$state" == "$want" ]] && return 0
    case "$state" in
      succeeded | failed | canceled)
        fail "run $id ended $state, not $want: $(curl -sS --max-time 5 "$server/runs/$id" | jq -c '{error, exit_status}')"
        ;;
    esac
    sleep 0.2
  done
  fail "run $id did not reach $want within $limit s (last state: ${state:-none})"
}
