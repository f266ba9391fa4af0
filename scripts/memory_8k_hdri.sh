#!/usr/bin/env bash
# The peak memory of a render under an 8192 x 4096 HDRI (docs/scaling.md, "Memory per rank"):
# makes a CIE clear sky of that size, renders scenes/cycles_comparison.json under it at 96 x 72
# px and 8 spp, and prints wall time, user time and peak RSS. Needs build/ (scripts/test.sh).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
brdfkit="${BRDFKIT:-$root/build/cli/brdfkit}"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$brdfkit" sky --type 12 --sun-elevation 35 --sun-azimuth 200 --width 8192 --out "$work/sky8k.exr" >/dev/null
python3 - "$root/scenes/cycles_comparison.json" "$work" <<'PY'
import json, sys
scene = json.load(open(sys.argv[1]))
scene["camera"]["resolution"] = [96, 72]
scene["environment"]["hdri"] = "sky8k.exr"
scene["render"]["spp"] = 8
json.dump(scene, open(sys.argv[2] + "/scene8k.json", "w"))
PY
/usr/bin/time -f "8k HDRI render: %e s wall, %U s user, peak RSS %M KB" \
    "$brdfkit" render "$work/scene8k.json" --out "$work/out.exr" >/dev/null
