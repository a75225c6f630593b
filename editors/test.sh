#!/usr/bin/env bash
# The editor tests with real clients (issue 16 item 4), after `cargo test` built robc:
#  1. the TextMate grammar in a real TextMate engine (vscode-textmate + vscode-oniguruma):
#     every example tokenised against the reviewed editors/tests/textmate.snap, and the
#     playground's reader of the grammar giving the same tokens;
#  2. headless Neovim (Debian's package) opening examples/f16.rt with an error introduced,
#     attaching `robc lsp`, and the diagnostic it shows checked.
# Installs what is missing: node and npm, the two npm packages (from the lock file), neovim.
# Env: ROBC (default target/debug/robc, built if missing); ROBC_UPDATE_SNAPSHOTS=1 rewrites
# the TextMate snapshot (review the diff).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
say() { printf '[editors/test] %s\n' "$*"; }

apt_updated=
need_apt() {
  if [ -z "$apt_updated" ]; then apt-get update -qq; apt_updated=1; fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@"
}

ROBC="$(realpath -m "${ROBC:-$ROOT/target/debug/robc}")"
if [ ! -x "$ROBC" ]; then
  say "building robc"
  (cd "$ROOT" && cargo build --quiet --bin robc)
fi

# 1. TextMate.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  say "installing node and npm"
  need_apt nodejs npm
fi
TESTS="$HERE/tests"
if [ ! -f "$TESTS/node_modules/.package-lock.json" ] || [ "$TESTS/package-lock.json" -nt "$TESTS/node_modules/.package-lock.json" ]; then
  say "installing vscode-textmate and vscode-oniguruma"
  (cd "$TESTS" && npm ci --no-audit --no-fund --loglevel=error)
fi
node "$TESTS/textmate.mjs"

# 2. Neovim.
if ! command -v nvim >/dev/null; then
  say "installing Debian's neovim"
  need_apt neovim
fi
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
# The error: the pitch inertia misspelt in `der q`.
sed 's|^\(    der q *= M / \)Iyy$|\1Iyyy|' "$ROOT/examples/f16.rt" > "$WORK/f16.rt"
grep -q 'M / Iyyy$' "$WORK/f16.rt" || { say "could not introduce the error into examples/f16.rt"; exit 1; }
(cd "$WORK" && ROBC="$ROBC" EXPECT_NAME=Iyyy timeout 300 \
  nvim --headless --clean -n -c "luafile $TESTS/nvim.lua" f16.rt)
say "passed"
