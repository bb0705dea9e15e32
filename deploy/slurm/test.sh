#!/usr/bin/env bash
# The Slurm recipe end to end on a single-node Slurm (deploy/slurm/single-node.sh brings one up
# from Debian's packages): a sweep whose merge equals the unsharded compare byte for byte, with
# paths that have spaces, submitted from another folder; a failed shard (no result, the merge
# cancelled, the shard named); a re-run into the same folder with fewer shards (the new result
# only); `sbatch` on the recipe (refused, saying how). As root; run by hand, or by `.ci/run`
# with TANDEM_SLURM_TEST=1.
#
#   bash deploy/slurm/test.sh [TANDEM_BINARY]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bin="${1:-${TANDEM:-$repo/target/release/tandem}}"
[[ -x "$bin" ]] || { echo "test.sh: $bin: no tandem binary (cargo build --release)" >&2; exit 2; }
bash "$repo/deploy/slurm/single-node.sh" start
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
out="$work/sweep out"
scene="$repo/scenes/desktop_assembly.toml"
check() { if ! eval "$1"; then echo "FAILED: $2" >&2; exit 1; fi; echo "ok: $2"; }
# Waits (at most 10 minutes) until none of our jobs is queued or running.
settle() {
  for _ in $(seq 1 200); do
    [[ -z "$(squeue -h -u "$(id -un)" -n tandem-sweep,tandem-merge,tandem-report)" ]] && return 0
    sleep 3
  done
  echo "FAILED: jobs still queued after 10 minutes" >&2
  squeue >&2
  exit 1
}
sweep() { (cd "$work" && SHARDS="$1" SEEDS=4 TANDEM="$2" OUT="$out" bash "$repo/deploy/slurm/sweep.sbatch"); settle; }

"$bin" compare "$scene" --seeds 4 --json > "$work/unsharded.json" 2>/dev/null

sweep 3 "$bin"
check 'cmp -s "$work/unsharded.json" "$out/result.json"' "3 shards merge to the unsharded bytes"

# A shard that crashes: a wrapper that fails array task 1.
cat > "$work/flaky" <<FLAKY
#!/usr/bin/env bash
if [ "\${SLURM_ARRAY_TASK_ID:-}" = 1 ]; then echo "simulated crash" >&2; exit 3; fi
exec $(printf '%q' "$bin") "\$@"
FLAKY
chmod +x "$work/flaky"
sweep 3 "$work/flaky"
check '[[ ! -e "$out/result.json" && ! -e "$out/result.txt" ]]' "a failed shard leaves no result"
check '[[ ! -e "$out/merge.log" ]]' "the merge was cancelled, not run"
check 'grep -q "shard 1 of 3 failed" "$out/failed.txt" && grep -q "simulated crash" "$out/failed.txt"' "the failed shard is named, with why"

sweep 2 "$bin"
check 'cmp -s "$work/unsharded.json" "$out/result.json"' "a re-run with fewer shards gives the new result"
check '[[ ! -e "$out/shard-2.csv" && ! -e "$out/failed.txt" ]]' "nothing of the earlier sweeps is left"

job=$(cd "$work" && sbatch --parsable "$repo/deploy/slurm/sweep.sbatch")
for _ in $(seq 1 60); do [[ -z "$(squeue -h -j "$job" 2>/dev/null)" ]] && break; sleep 2; done
check 'grep -q "submit with .bash deploy/slurm/sweep.sbatch." "$work/slurm-$job.out"' "sbatch on the recipe refuses, saying how"
echo "the Slurm recipe passed"
