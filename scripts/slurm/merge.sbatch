#!/bin/bash
# Assembles the report once every shard of the array is done:
#   jid=$(sbatch --parsable --array=1-16 --export=ALL scripts/slurm/analyse.sbatch)
#   sbatch --dependency=afterok:${jid%%;*} --export=ALL scripts/slurm/merge.sbatch
# merge re-hashes the cohort's files and refuses, naming them, trials whose shard is missing
# or stale.
#SBATCH --job-name=legspring-merge
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --mem=4G
set -uo pipefail
: "${LEGSPRING:?set LEGSPRING to the legspring binary}" "${OUT:?set OUT}"
exec "$LEGSPRING" merge --out "$OUT" --jobs "${SLURM_CPUS_PER_TASK:-1}"
