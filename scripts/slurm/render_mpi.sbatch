#!/bin/bash
# render_mpi.sbatch — one frame rendered over MPI ranks (docs/scaling.md, "Renders over MPI"):
# every rank renders an interleaved share of the image's tiles at all samples, rank 0 reduces
# the film and writes the outputs; the image is bit-identical to a one-process render.
#
#   sbatch --nodes=16 --export=ALL,SCENE=car.json,OUT=car.exr,SPP=4096 scripts/slurm/render_mpi.sbatch
#
# SCENE       the scene file (paths in it relative to it); every node must see it and its files.
# OUT         the EXR to write (rank 0 writes it; a PNG beside it too).
# SPP         samples per pixel (required: a time budget cannot be split over ranks).
# CHECKPOINT  a folder on a shared file system for the ranks' finished passes (default
#             OUT.checkpoint). A requeued or resubmitted job with the same scene, seed and node
#             count resumes from it and ends with the same image as an uninterrupted run; delete
#             it after a successful job. A different node count starts over (refused, not mixed).
# BRDFKIT     the brdfkit binary (default: brdfkit on PATH), built with libopenmpi-dev present.
# RENDER_ARGS further options, e.g. "--seed 3 --max-depth 12" (word-split).
#
# Resources: one rank per node with every core of it (--threads 0 = all of them, TBB inside
# a rank). Memory per rank, measured (docs/scaling.md, peak RSS from /usr/bin/time): every rank
# holds the whole scene — 3.4 GiB with an 8192 × 4096 HDRI (the map and its sampling tables),
# 0.23 GiB for a 1.1M-triangle scene with a 1k HDRI — plus the film, 24 bytes per pixel (RGB
# radiance sums, float64) + 28 with a shadow catcher: 199 MB at 3840 × 2160. --mem
# below covers a 4k frame with an 8k HDRI. --time: one node's render time / nodes + loading
# (an 8k HDRI took minutes to load on a busy 2-core machine).
#SBATCH --job-name=brdfkit-render
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=32
#SBATCH --mem=8G
#SBATCH --time=02:00:00
#SBATCH --output=brdfkit-render-%j.log
#SBATCH --requeue
set -euo pipefail

: "${SCENE:?set SCENE to the scene file (sbatch --export=ALL,SCENE=scene.json,OUT=frame.exr,SPP=1024 ...)}"
: "${OUT:?set OUT to the EXR to write}"
: "${SPP:?set SPP to the samples per pixel}"
BRDFKIT="${BRDFKIT:-brdfkit}"
CHECKPOINT="${CHECKPOINT:-$OUT.checkpoint}"

# srun starts one rank per task (PMI_SIZE tells brdfkit it runs under MPI; --mpi makes it
# explicit). With Open MPI's own launcher instead: mpirun -np "$SLURM_NTASKS" --bind-to none ... (Open MPI binds a rank to one core by default: docs/scaling.md)
# shellcheck disable=SC2086  # RENDER_ARGS is a list of options, split on purpose
srun "$BRDFKIT" render "$SCENE" --mpi --out "$OUT" --png "${OUT%.exr}.png" --spp "$SPP" \
    --threads 0 --checkpoint "$CHECKPOINT" ${RENDER_ARGS:-}
