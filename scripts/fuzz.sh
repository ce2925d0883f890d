#!/usr/bin/env bash
# Runs girth's robustness suite (tests/robust_fuzz.rs) with N cases per property (default 10000),
# and N/100 full-size 1280x720 frames through the planner, then counts the outcomes: every case
# must end in Ok (finite, plausible numbers) or Err (a message), none may panic or exceed its time
# bound. Usage: scripts/fuzz.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/devnull.sh
N="${1:-10000}"
FULL=$(( N / 100 > 1 ? N / 100 : 1 ))
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
start=$(date +%s)
status=0
empty_dev_null
ROBUST_CASES="$N" ROBUST_FULL_CASES="$FULL" ROBUST_LOG=1 \
    cargo test --release --test main robust_fuzz -- --nocapture --test-threads 2 \
    >"$log" 2>&1 || status=$?
end=$(date +%s)
grep -E "^test |test result" "$log" || true
echo "cases per property: $N (full frames: $FULL), $(( end - start )) s"
awk '$1 == "robust" {
        n[$2]++; r[$2 " " $3]++; if ($4 > t[$2]) t[$2] = $4
     }
     END {
        for (p in n) printf "  %-22s %6d cases: %6d ok, %6d err, slowest %.3f s\n", p, n[p], r[p " ok"], r[p " err"], t[p]
     }' "$log" | sort
if grep -q "panicked" "$log"; then
    echo "FAILURES:"
    grep -B2 -A12 "panicked\|minimal failing" "$log" | head -80
fi
exit "$status"
