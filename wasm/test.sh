#!/usr/bin/env bash
# Browser test of the playground: builds it if needed (wasm/build.sh), installs Debian's
# chromium when missing, and runs wasm/tests/playground.mjs in headless Chromium via
# playwright-core (the script serves wasm/dist on 127.0.0.1 itself and stops the server).
# Screenshots go to wasm/screenshots/. Env: ROBC_REQUIRE_FULL=1 makes the synthesis,
# simulation and codegen checks unconditional; ROBC_UPDATE_PERF=1 rewrites the playground
# section of docs/performance.md with the measured size and timings.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$HERE/build.sh"
if [ ! -x /usr/bin/chromium ]; then
  echo "[wasm/test] installing Debian's chromium"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi
node "$HERE/tests/playground.mjs"
