#!/usr/bin/env bash
# same_outputs.sh OLD_BRDFKIT NEW_BRDFKIT [WORK_DIR] — runs one fixed set of jobs (the quick
# demo, renders with an extracted sun, a shadow catcher and a backplate, a CIE sky, HDRI
# analysis and extraction, a table conversion, a plan, a simulated capture and its fit) with
# each binary, and compares every file they write by scripts/output_digest.py (pixels of EXRs,
# bytes of tables, journals and PNGs, JSON without its timings). Prints the files that differ
# and exits 1 if any does: the check that a refactoring changed no image and no table
# (docs/design.md#checking-a-refactoring). Takes about a minute per binary on 2 cores.
set -euo pipefail
if [ $# -lt 2 ]; then echo "usage: scripts/same_outputs.sh OLD_BRDFKIT NEW_BRDFKIT [WORK_DIR]" >&2; exit 2; fi
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
old=$(realpath "$1"); new=$(realpath "$2")
work=${3:-$(mktemp -d)}
shared="$repo/../shared/data"
hdri="$shared/hdri/syferfontein_18d_clear_1k.hdr"

jobs() {
    echo "same_outputs: $1 into $2" >&2
    local b=$1 o=$2
    mkdir -p "$o"
    cd "$repo"
    "$b" demo --quick --out "$o/demo" >"$o/demo.txt" 2>&1
    "$b" render scenes/cycles_comparison_catcher_extracted.json --spp 4 --threads 2 --out "$o/catcher.exr" \
        --png "$o/catcher.png" --shadow-out "$o/catcher_shadow.exr" >/dev/null 2>&1
    "$b" render scenes/daylight_car.json --spp 2 --threads 2 --out "$o/car.exr" --png "$o/car.png" >/dev/null 2>&1
    "$b" sky --type 12 --sun-elevation 35 --sun-azimuth 120 --width 256 --out "$o/sky.exr" --json >"$o/sky.json"
    "$b" hdri analyze "$hdri" --json --overlay "$o/overlay.png" >"$o/analyze.json"
    "$b" hdri extract "$hdri" --out-hdri "$o/clipped.exr" --out-lights "$o/lights.json" --json >"$o/extract.json"
    "$b" convert analytic:pearl-colorshift "$o/pearl.bkt" --grid fast >/dev/null 2>&1
    "$b" convert "$o/pearl.bkt" "$o/pearl.binary" >/dev/null
    "$b" plan --kind uniform --out "$o/plan.csv" >/dev/null
    "$b" capture --device sim --sim-material analytic:metallic-blue --plan "$o/plan.csv" --out "$o/session" \
        --seed 3 >/dev/null 2>&1
    "$b" fit "$o/session" --preset fast --out "$o/fit.bkt" --holdout 0.1 --report "$o/fit_report.json" >/dev/null 2>&1
}

jobs "$old" "$work/old"
jobs "$new" "$work/new"
# The report pages and logs carry timings and versions; what they show is checked through the
# files they are made from.
skip='(^|/)(index\.html|.*\.log|demo\.txt)$'
python3 "$repo/scripts/output_digest.py" "$work/old" "$skip" >"$work/old.digest"
python3 "$repo/scripts/output_digest.py" "$work/new" "$skip" >"$work/new.digest"
if diff "$work/old.digest" "$work/new.digest" >"$work/digest.diff"; then
    echo "same_outputs: $(wc -l <"$work/new.digest") files, all the same ($work)"
else
    echo "same_outputs: these differ ($work):"
    cat "$work/digest.diff"
    exit 1
fi
