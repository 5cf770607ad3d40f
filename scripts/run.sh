#!/usr/bin/env bash
# Builds tube-dem and starts the job service: dem-server on 127.0.0.1:8080 with its
# data (run store and run folders) in data/server. Idempotent: re-running rebuilds
# only what changed and continues the queue where the last server left it.
# Usage: scripts/run.sh [dem-server options]   e.g. scripts/run.sh --port 9000 --workers 2
# (the engine CLI alone: build/bin/dem run SPEC.json --out DIR; see README.md)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh --serve
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DTUBE_SERVICE=ON
# Only what serving needs: the engine, the server (with its web page) and the client.
cmake --build build -j "$(nproc)" --target dem dem-server demctl
# Defaults first: options given on the command line come later and win.
exec ./build/bin/dem-server --host 127.0.0.1 --port 8080 --data data/server "$@"
