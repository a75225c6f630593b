#!/usr/bin/env bash
# Issue 18 item 6, the resource test: a spec at every documented limit at once
# (tests/data/every_limit.rt: 20 states, 10 uncertain parameters, order 10, 1000 constants)
# is compiled by the release build under a 4 GiB memory cap and a 60 s watchdog. robc must
# finish (exit 0) or refuse it with a coded diagnostic (exit 1 with `error[E....]`); a crash,
# an abort on a failed allocation (exit 134), a kill or the watchdog (exit 124) fail. The
# release build is the product a user runs; a debug build is ten times slower.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --release --quiet --bin robc
spec=tests/data/every_limit.rt
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
start=$(date +%s)
set +e
(
    ulimit -v $((4 * 1024 * 1024))
    timeout 60 target/release/robc compile "$spec" >"$out/stdout" 2>"$out/stderr"
)
rc=$?
set -e
took=$(($(date +%s) - start))
echo "resource-test: exit $rc after ${took} s" >&2
case $rc in
0) ;;
1)
    if ! grep -Eq '^error\[E0[0-9]{3}\]' "$out/stderr"; then
        echo "resource-test: exit 1 without a coded diagnostic:" >&2
        cat "$out/stderr" >&2
        exit 1
    fi
    grep -E '^error\[E0[0-9]{3}\]' "$out/stderr" | head -1 >&2
    ;;
*)
    echo "resource-test: robc did not finish within 60 s and 4 GiB (exit $rc):" >&2
    tail -20 "$out/stderr" >&2
    exit 1
    ;;
esac
if grep -q 'panicked' "$out/stderr"; then
    echo "resource-test: robc panicked:" >&2
    cat "$out/stderr" >&2
    exit 1
fi
