#!/usr/bin/env bash
# Runs every check robc has: formatting (Rust and the .rt examples), lints, the API docs (no warning), the whole test
# suite, the resource test (scripts/resource-test.sh: a spec at every documented limit,
# release build, under a memory cap and a watchdog), the editor tests (editors/test.sh: the TextMate grammar in vscode-textmate, robc lsp
# in headless Neovim) and the playground's browser test (wasm/test.sh: builds the
# WebAssembly page and drives headless Chromium). Installs the rustfmt and clippy components
# first if they are missing; the two scripts install their node packages, Neovim and
# Chromium when missing.
set -euo pipefail
cd "$(dirname "$0")/.."

need_component() {
    if ! cargo "$1" --version >/dev/null 2>&1; then
        echo "test-all: installing the missing $2 component" >&2
        rustup component add "$2"
    fi
}
need_component fmt rustfmt
need_component clippy clippy

echo "== cargo fmt --check" >&2
cargo fmt --all --check
echo "== cargo clippy --all-targets -- -D warnings" >&2
cargo clippy --workspace --all-targets -- -D warnings
# The public API's docs, and the generated module's (examples/f16-controller includes it).
echo "== cargo doc --no-deps --workspace (warnings are errors)" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --quiet --no-deps --workspace
echo "== cargo test --workspace" >&2
cargo test --workspace
echo "== bash scripts/resource-test.sh" >&2
bash scripts/resource-test.sh
# cargo test built target/debug/robc (the integration tests run it).
echo "== robc fmt --check examples/*.rt" >&2
target/debug/robc fmt --check examples/*.rt
echo "== bash editors/test.sh" >&2
ROBC=target/debug/robc bash editors/test.sh
echo "== bash wasm/test.sh" >&2
ROBC_REQUIRE_FULL=1 bash wasm/test.sh
echo "test-all: everything passed" >&2
