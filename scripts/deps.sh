#!/usr/bin/env bash
# Installs the Debian packages tube-dem needs, only those missing. Idempotent;
# run by scripts/run.sh (--serve: what building and serving need) and by
# scripts/test.sh (everything, the test suite's tools included).
# Usage: scripts/deps.sh [--serve]
set -euo pipefail

packages=(
  build-essential cmake ninja-build git pkg-config
  libeigen3-dev libhdf5-dev nlohmann-json3-dev libvalijson-dev
  libcpp-httplib-dev libsqlite3-dev
  libssl-dev  # dem-server's HTTPS (--tls-cert/--tls-key)
  curl      # the README's examples
)
if [ "${1:-}" != "--serve" ]; then
  packages+=(
    libgtest-dev
    jq        # the curl walk-through tests (tests/curl/)
    openssl   # the HTTPS walk-through (tests/curl/https.sh) makes its certificate
    chromium  # the web page's end-to-end tests (tests/web/, driven by playwright-core)
  )
fi
# npm: the build vendors the web page's libraries with it (server/web/web.cmake),
# the server tests validate the OpenAPI document and the web tests drive Chromium
# with npm packages. Only when no npm is on the PATH (a Node.js install that bundles
# npm is kept as it is).
if ! command -v npm >/dev/null 2>&1; then packages+=(npm); fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]})); then
  echo "tube-dem: installing missing Debian packages: ${missing[*]}" >&2
  sudo=""
  if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -q
  $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
