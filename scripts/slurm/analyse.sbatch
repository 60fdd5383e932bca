#!/bin/bash
# A legspring cohort as a SLURM array: one shard per task, into the shared cache of OUT.
# Prefer `legspring slurm COHORT --out OUT --tasks N --write DIR`, which fills in the paths;
# this template reads them from the environment instead:
#   LEGSPRING=/path/to/legspring COHORT=/shared/cohort OUT=/shared/out \
#     sbatch --array=1-16 --export=ALL scripts/slurm/analyse.sbatch
#SBATCH --job-name=legspring-analyse
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --mem=4G
set -uo pipefail
: "${LEGSPRING:?set LEGSPRING to the legspring binary}" "${COHORT:?set COHORT}" "${OUT:?set OUT}"
# Exit 1 means some trials failed (reported by the merge); only 2 (the run could not start)
# fails the task and so holds back the merge.
"$LEGSPRING" run "$COHORT" --out "$OUT" --shard auto --jobs "${SLURM_CPUS_PER_TASK:-1}"
code=$?
[ "$code" -eq 0 ] || [ "$code" -eq 1 ] || exit "$code"
