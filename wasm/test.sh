#!/usr/bin/env bash
# Browser test of the playground: builds it if needed (wasm/build.sh), installs Debian's
# chromium when missing, and runs wasm/tests/playground.mjs in headless Chromium via
# playwright-core (the script serves wasm/dist on 127.0.0.1 itself and stops the server).
# Screenshots go to wasm/screenshots/. The playground's gains for every examples/*.rt are
# compared bit for bit with those of `robc compile --emit json`, run with the robc binary in
# ROBC (default target/debug/robc, which scripts/test-all.sh's cargo test has built; built
# here if missing). Env: ROBC_REQUIRE_FULL=1 makes the synthesis, simulation and codegen
# checks unconditional; ROBC_UPDATE_PERF=1 rewrites the playground section of
# docs/performance.md with the measured size and timings.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
bash "$HERE/build.sh"
ROBC="$(realpath -m "${ROBC:-$ROOT/target/debug/robc}")"
if [ ! -x "$ROBC" ]; then
  echo "[wasm/test] building robc for the CLI's JSON ($ROBC is missing)"
  (cd "$ROOT" && cargo build --quiet --bin robc)
fi
if [ ! -x /usr/bin/chromium ]; then
  echo "[wasm/test] installing Debian's chromium"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi
ROBC="$ROBC" node "$HERE/tests/playground.mjs"
