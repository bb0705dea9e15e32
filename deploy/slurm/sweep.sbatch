#!/usr/bin/env bash
# A Tandem sweep on Slurm: `tandem compare` as a job array, one shard per array task, then a
# merge job that runs when every shard has succeeded and is cancelled when one fails; a report
# job then names the failed shards.
#
#   submit:  SHARDS=8 SEEDS=500 bash deploy/slurm/sweep.sbatch     (from any folder)
#   result:  $OUT/result.json and $OUT/result.txt, written only by a merge that succeeded
#   failure: $OUT/failed.txt names each failed shard and ends with its log's last lines
#
# Settings (environment, with defaults; relative paths are taken from the repository root):
# SHARDS (8), SEEDS (100), SCENE (scenes/desktop_assembly.toml), OUT (sweep-out), TANDEM (the
# binary: target/release/tandem), CPUS (2, per shard; the shard's thread pool gets as many),
# SHARD_TIME (01:00:00), MERGE_TIME (00:10:00). OUT must be on a filesystem every node sees.
# Submitting clears OUT's shard files, logs and results of an earlier sweep.
#
# `sbatch deploy/slurm/sweep.sbatch` would run the submission itself on a compute node; it
# refuses, saying how to submit (its message is in slurm-JOBID.out).
#SBATCH --job-name=tandem-sweep
set -euo pipefail

fail() {
  echo "sweep.sbatch: $*" >&2
  exit 2
}

if [[ -z "${SLURM_ARRAY_TASK_ID:-}" ]]; then
  [[ -z "${SLURM_JOB_ID:-}" ]] ||
    fail "submit with \`bash deploy/slurm/sweep.sbatch\` (it submits the shards and the merge), not with sbatch"
  repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
  from_repo() { if [[ "$1" = /* ]]; then echo "$1"; else echo "$repo/$1"; fi; }
  SHARDS="${SHARDS:-8}"
  SEEDS="${SEEDS:-100}"
  CPUS="${CPUS:-2}"
  SCENE="$(from_repo "${SCENE:-scenes/desktop_assembly.toml}")"
  OUT="$(from_repo "${OUT:-sweep-out}")"
  TANDEM="$(from_repo "${TANDEM:-target/release/tandem}")"
  [[ "$SHARDS" =~ ^[1-9][0-9]*$ ]] || fail "SHARDS must be a whole number >= 1, got '$SHARDS'"
  [[ "$SEEDS" =~ ^[1-9][0-9]*$ ]] || fail "SEEDS must be a whole number >= 1, got '$SEEDS'"
  [[ -x "$TANDEM" ]] || fail "$TANDEM: no tandem binary there (cargo build --release, or set TANDEM)"
  [[ -f "$SCENE" ]] || fail "$SCENE: no scene file there (set SCENE)"
  command -v sbatch >/dev/null || fail "sbatch not found: is this a Slurm submit host?"
  mkdir -p "$OUT"
  # An earlier sweep's files would pass for this one's.
  rm -f "$OUT"/shard-*.csv "$OUT"/shard-*.log "$OUT"/result.json "$OUT"/result.txt \
    "$OUT"/result.*.tmp "$OUT"/merge.log "$OUT"/report.log "$OUT"/failed.txt
  export SHARDS SEEDS SCENE OUT TANDEM CPUS
  array=$(sbatch --parsable --export=ALL --job-name=tandem-sweep --array="0-$((SHARDS - 1))" \
    --cpus-per-task="$CPUS" --time="${SHARD_TIME:-01:00:00}" \
    --output="$OUT/shard-%a.log" "${BASH_SOURCE[0]}")
  # The merge reads exactly this sweep's shards, writes beside the results and moves them
  # into place only when both merges succeeded.
  shards=""
  for ((i = 0; i < SHARDS; i++)); do shards+=" $(printf '%q' "$OUT/shard-$i.csv")"; done
  json=$(printf '%q' "$OUT/result.json")
  txt=$(printf '%q' "$OUT/result.txt")
  bin=$(printf '%q' "$TANDEM")
  merge=$(sbatch --parsable --job-name=tandem-merge --dependency="afterok:${array}" \
    --kill-on-invalid-dep=yes --time="${MERGE_TIME:-00:10:00}" --cpus-per-task=1 \
    --output="$OUT/merge.log" \
    --wrap="set -e; $bin merge$shards --json > $json.tmp; $bin merge$shards > $txt.tmp; mv $json.tmp $json; mv $txt.tmp $txt")
  # When a shard failed: which, and why (its log's end).
  report="for i in \$(seq 0 $((SHARDS - 1))); do f=$(printf '%q' "$OUT")/shard-\$i; if ! tail -n 1 \"\$f.csv\" 2>/dev/null | grep -qx '# end'; then echo \"shard \$i of $SHARDS failed; the end of \$f.log:\"; tail -n 5 \"\$f.log\" 2>/dev/null | sed 's/^/  /'; fi; done > $(printf '%q' "$OUT/failed.txt"); cat $(printf '%q' "$OUT/failed.txt")"
  notok=$(sbatch --parsable --job-name=tandem-report --dependency="afternotok:${array}" \
    --kill-on-invalid-dep=yes --time=00:05:00 --cpus-per-task=1 \
    --output="$OUT/report.log" --wrap="$report")
  echo "array job $array ($SHARDS shards), merge job $merge, failure report job $notok"
  echo "results in $OUT"
  exit 0
fi

# One array task: its shard of the sweep, on the CPUs Slurm gave it.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-${CPUS:-2}}"
exec "$TANDEM" compare "$SCENE" --seeds "$SEEDS" --shard "auto/$SHARDS" \
  --csv "$OUT/shard-$SLURM_ARRAY_TASK_ID.csv"
