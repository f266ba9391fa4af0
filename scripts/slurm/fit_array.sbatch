#!/bin/bash
# fit_array.sbatch — fit a manifest of materials as a Slurm job array: one `brdfkit batch fit`
# task per array element, each fitting every N-th entry of the manifest (entries K, K+N, ...).
#
#   sbatch --array=0-7 --export=ALL,MANIFEST=paints.manifest scripts/slurm/fit_array.sbatch
#
# MANIFEST  one 'INPUT PRESET OUTPUT.bkt' per line, '#' comments, paths relative to the manifest
#           (docs/fitting.md, "Batch fits"); relative MANIFEST paths are relative to the folder
#           sbatch was called from (Slurm starts the job there).
# BRDFKIT   the brdfkit binary (default: brdfkit on PATH).
# BATCH_FIT_ARGS  further options for every fit, e.g. "--seed 3 --bands xyz" (word-split).
#
# Use a contiguous --array range (0-7, or 1-8: the minimum is subtracted). Tasks are independent
# and resumable: a requeued, timed-out or preempted task skips the tables already written
# (written atomically) and fits the rest, so `--requeue` and plain resubmission are both safe.
#
# Resources per task (measured with /usr/bin/time -v; docs/scaling.md "## Batch fits"): one fit
# at a time with --threads = the CPUs given (RGB bands are solved in parallel, one thread each,
# so 2-3 CPUs help, more do not). Peak RSS of one fit, Cornell paint (1.4k samples) / 100k
# simulated samples: fast 102 / 309 MiB, balanced 226 / 434 MiB, accurate 820 / 1037 MiB.
# Wall time per fit on an idle 2-core node: fast 2-15 s, balanced 8-20 s, accurate 40-70 s.
# --mem=1G covers fast and balanced up to 100k samples; use --mem=2G for accurate.
# --time: entries per task x the wall time per fit x ~2 for a busy node.
#SBATCH --job-name=brdfkit-fit
#SBATCH --cpus-per-task=2
#SBATCH --mem=1G
#SBATCH --time=01:00:00
#SBATCH --output=brdfkit-fit-%A_%a.log
#SBATCH --requeue
set -euo pipefail

: "${MANIFEST:?set MANIFEST to the manifest file (sbatch --export=ALL,MANIFEST=paints.manifest ...)}"
: "${SLURM_ARRAY_TASK_ID:?not a job-array task: submit with sbatch --array=0-N (SLURM_ARRAY_TASK_ID unset)}"
: "${SLURM_ARRAY_TASK_COUNT:?SLURM_ARRAY_TASK_COUNT unset (Slurm sets it for job arrays)}"
BRDFKIT="${BRDFKIT:-brdfkit}"
task_index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))

# shellcheck disable=SC2086  # BATCH_FIT_ARGS is a list of options, split on purpose
exec "$BRDFKIT" batch fit "$MANIFEST" --task-index "$task_index" --task-count "$SLURM_ARRAY_TASK_COUNT" \
    --threads "${SLURM_CPUS_PER_TASK:-2}" ${BATCH_FIT_ARGS:-}
