#!/usr/bin/env bash
# Checks that the files vendored under tests/data are still the shared originals they were
# copied from (the tests themselves read nothing outside the repository). Run from the
# repository's root; files whose original is absent on this machine are skipped.
set -euo pipefail
status=0
check() {
    local vendored=$1 original=$2
    if [[ ! -f $original ]]; then
        echo "skip: $original absent"
    elif cmp -s "$vendored" "$original"; then
        echo "ok: $vendored"
    else
        echo "STALE: $vendored differs from $original: copy it again" >&2
        status=1
    fi
}
check tests/data/bench_matrices.json ../shared/bench/matrices.json
exit $status
