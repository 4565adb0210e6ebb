#!/bin/bash
# One frame split over a Slurm job array, then merged: 16 parts, one task each.
#   sbatch docs/farm-slurm.sh              (renders the parts)
#   sbatch --dependency=afterok:JOBID --array=0 --export=MERGE=1 docs/farm-slurm.sh
#SBATCH --job-name=shadowlayers
#SBATCH --array=1-16
#SBATCH --cpus-per-task=16
#SBATCH --time=04:00:00
#SBATCH --output=logs/%x-%A_%a.log
set -euo pipefail
N=16
SCENE=scenes/demo.pbrt
OUT=frames/demo
mkdir -p "$OUT" logs
if [ -n "${MERGE:-}" ]; then
    exec build/shadowlayers merge "$OUT"/part-*.exr -o "$OUT/frame.exr"
fi
I=$SLURM_ARRAY_TASK_ID
# Same flags for every part (the merge refuses parts of other settings); the
# checkpoint lets a requeued task go on where it stopped.
exec build/shadowlayers render "$SCENE" --spp 1024 --seed 1 --threads "$SLURM_CPUS_PER_TASK" \
    --part "$I/$N" -o "$OUT/part-$I.exr" --quiet --no-preview \
    --checkpoint "$OUT/part-$I.ckpt" --checkpoint-every 600
