#!/usr/bin/env bash
# A Tandem sweep on Slurm: `tandem compare` as a job array, one shard per array task, then a
# merge job that starts when every shard has succeeded (--dependency=afterok).
#
#   submit:  SHARDS=8 SEEDS=500 bash deploy/slurm/sweep.sbatch
#            (from the repository root; prints the two job ids)
#   result:  $OUT/result.json and $OUT/result.txt once the merge job has run
#
# Settings (environment, with defaults): SHARDS (8), SEEDS (100), SCENE
# (scenes/desktop_assembly.toml), OUT (sweep-out), TANDEM (the binary: target/release/tandem).
#SBATCH --job-name=tandem-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=sweep-out/shard-%a.log
set -euo pipefail

SHARDS="${SHARDS:-8}"
SEEDS="${SEEDS:-100}"
SCENE="${SCENE:-scenes/desktop_assembly.toml}"
OUT="${OUT:-sweep-out}"
TANDEM="${TANDEM:-target/release/tandem}"

if [[ -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  # Not inside Slurm: submit the array and the merge that depends on it.
  mkdir -p "$OUT"
  export SHARDS SEEDS SCENE OUT TANDEM
  array=$(sbatch --parsable --export=ALL --array="0-$((SHARDS - 1))" \
    --output="$OUT/shard-%a.log" "$0")
  merge=$(sbatch --parsable --export=ALL --dependency="afterok:${array}" \
    --job-name=tandem-merge --output="$OUT/merge.log" \
    --wrap="$TANDEM merge $OUT/shard-*.csv --json > $OUT/result.json && $TANDEM merge $OUT/shard-*.csv > $OUT/result.txt")
  echo "array job $array ($SHARDS shards), merge job $merge"
  exit 0
fi

# One array task: its shard of the sweep (the index comes from SLURM_ARRAY_TASK_ID).
exec "$TANDEM" compare "$SCENE" --seeds "$SEEDS" --shard "auto/$SHARDS" \
  --csv "$OUT/shard-$SLURM_ARRAY_TASK_ID.csv"
