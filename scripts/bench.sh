#!/usr/bin/env bash
# bench.sh — build (Release, as scripts/setup.sh does) and run every benchmark in bench/.
# To regenerate the tables of docs/performance.md and docs/accuracy.md from the benchmarks, use
# bench/run instead (it builds the same way).
#   scripts/bench.sh [--benchmark_filter=REGEX] ...   (arguments go to each benchmark binary)
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$repo/scripts/setup.sh"
for b in "$repo"/build/bench/*_bench; do
  [ -x "$b" ] || continue
  echo "== $(basename "$b")"
  "$b" "$@"
done
