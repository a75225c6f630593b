#!/usr/bin/env bash
# Builds the robc playground into wasm/dist (gitignored):
#   robc-wasm for wasm32-unknown-unknown (profile wasm-release: opt-level z, lto, 1 codegen
#   unit), wasm-bindgen of the exact version pinned in wasm/Cargo.toml, and the page bundled
#   with esbuild. Installs what is missing (rust target, wasm-bindgen-cli, node packages);
#   quick when everything is present and up to date.
# Serve the result with:  node wasm/tests/serve.mjs   (or: python3 -m http.server -d wasm/dist 8000)
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"
DIST="$HERE/dist"
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
say() { printf '[wasm/build] %s\n' "$*"; }

# 1. The Rust target.
if ! rustup target list --installed 2>/dev/null | grep -qx wasm32-unknown-unknown; then
  say "installing the wasm32-unknown-unknown target"
  rustup target add wasm32-unknown-unknown
fi

# 2. wasm-bindgen-cli of exactly the crate's version (the pin in wasm/Cargo.toml).
WB_VERSION="$(sed -n 's/^wasm-bindgen = "=\([0-9.]*\)".*/\1/p' "$HERE/Cargo.toml")"
[ -n "$WB_VERSION" ] || { echo "wasm/Cargo.toml must pin wasm-bindgen with =x.y.z" >&2; exit 1; }
if ! command -v wasm-bindgen >/dev/null || [ "$(wasm-bindgen --version | awk '{print $2}')" != "$WB_VERSION" ]; then
  say "installing wasm-bindgen-cli $WB_VERSION (takes a few minutes once)"
  cargo install wasm-bindgen-cli --version "$WB_VERSION"
fi

# 3. Node and the page's packages (CodeMirror, esbuild, playwright-core), from package-lock.json.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  say "installing node and npm"
  apt-get update -qq && apt-get install -y -qq nodejs npm
fi
if [ ! -f "$HERE/node_modules/.package-lock.json" ] || [ "$HERE/package-lock.json" -nt "$HERE/node_modules/.package-lock.json" ]; then
  say "installing node packages"
  (cd "$HERE" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
fi

# 4. The WebAssembly module.
say "cargo build --profile wasm-release --target wasm32-unknown-unknown -p robc-wasm"
(cd "$ROOT" && cargo build --quiet --profile wasm-release --target wasm32-unknown-unknown -p robc-wasm)
WASM="$TARGET_DIR/wasm32-unknown-unknown/wasm-release/robc_wasm.wasm"

# 5. Bindings and the page.
rm -rf "$DIST"
mkdir -p "$DIST/pkg"
wasm-bindgen --target web --no-typescript --remove-name-section --remove-producers-section --out-dir "$DIST/pkg" "$WASM"
"$HERE/node_modules/.bin/esbuild" "$HERE/www/main.js" --bundle --minify --format=esm --target=es2022 \
  --log-level=warning --outfile="$DIST/main.js"
cp "$HERE/www/worker.js" "$HERE/www/index.html" "$HERE/www/style.css" "$DIST/"

RAW=$(stat -c %s "$DIST/pkg/robc_wasm_bg.wasm")
GZ=$(gzip -9 -c "$DIST/pkg/robc_wasm_bg.wasm" | wc -c)
say "done: $DIST (robc_wasm_bg.wasm $((RAW / 1024)) KiB, $((GZ / 1024)) KiB gzipped)"
