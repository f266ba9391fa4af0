#!/usr/bin/env bash
# demo.sh — install what is missing, build, and run `brdfkit demo` (results in demo-out/).
# Extra arguments go to `brdfkit demo` (e.g. scripts/demo.sh --quick --out /tmp/demo).
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$repo/scripts/setup.sh"
cd "$repo"
exec "$repo/build/cli/brdfkit" demo "$@"
