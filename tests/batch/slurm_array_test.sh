#!/usr/bin/env bash
# `facsmap batch` on a real Slurm (Debian's slurm-wlm + munge, one node on this machine, started and stopped here):
# 16 ICT-FaceKit identity targets, a job array of 4 shards from `--emit slurm`; array task 2 is cancelled (scancel)
# after its first target, resubmitted alone, and resumes (its finished target is verified and skipped); the merge
# runs as a Slurm job after the array. The merged tree must be byte-identical to a clean single-process run of the
# same manifest. Every daemon this test started is stopped, whatever happens.
# Usage: slurm_array_test.sh FACSMAP SOURCE_TREE WORK
set -euo pipefail
facsmap="$1" tree="$2" work="$3"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/batch_inputs.sh"
source "$here/slurm_cluster.sh"
data="${FACSMAP_DATA:-$tree/../shared/data}"
[[ -d "$data/ict-facekit" ]] || { echo "FAIL: shared data not found at $data" >&2; exit 1; }
fail() {
  echo "FAIL: $*" >&2
  slurm_cluster_logs
  exit 1
}
rm -rf "$work" && mkdir -p "$work/cluster"
trap slurm_cluster_stop EXIT
start=$SECONDS

batch_inputs "$work/in" 16 "$facsmap" "$data" "$tree"
m="$work/in/manifest.json"
"$facsmap" batch "$m" --out "$work/clean" --threads 2 >"$work/clean.log" 2>&1 || fail "the clean run failed: $(tail -3 "$work/clean.log")"
echo "clean single-process run: $((SECONDS - start)) s"

slurm_cluster_start "$work/cluster"
out="$work/slurm"
"$facsmap" batch "$m" --out "$out" --emit slurm --shards 4 --cpus-per-task 1 --time 30 --mem 2000M >/dev/null
t0=$SECONDS
job="$(sbatch --parsable "$out/batch.sbatch")"
# Task 2 is cancelled once its first target is done and its second has started.
for ((i = 0; i < 600; i++)); do
  if grep -q "target 2 of 4" "$out/logs/shard-2.job-$job.log" 2>/dev/null; then
    break
  fi
  sleep 0.5
done
grep -q "target 2 of 4" "$out/logs/shard-2.job-$job.log" || fail "array task 2 never reached its second target"
scancel "${job}_2"
slurm_wait_job "$job" 900 || fail "the array did not finish"
echo "array of 4 (task 2 cancelled): $((SECONDS - t0)) s"
if "$facsmap" batch "$m" --out "$out" --merge 4 >/dev/null 2>"$work/merge.err"; then
  fail "merging with a cancelled shard succeeded"
fi

t0=$SECONDS
again="$(sbatch --parsable --array=2 "$out/batch.sbatch")"
merge="$(sbatch --parsable --dependency=afterany:"$again" "$out/merge.sbatch")"
slurm_wait_job "$again" 900 || fail "the resubmitted task did not finish"
slurm_wait_job "$merge" 300 || fail "the merge job did not finish"
first_try="$(grep -c ': transfer done' "$out/logs/shard-2.job-$job.log" || true)"
[[ "$first_try" -ge 1 ]] || fail "the cancelled try of task 2 completed no transfer"
grep -q ': transfer skipped' "$out/logs/shard-2.job-$again.log" || fail "the resubmitted task skipped nothing"
echo "resubmitted task 2 and the merge: $((SECONDS - t0)) s"
python3 - "$out/shards/shard-2-of-4.json" <<'PY' || fail "the resubmitted shard did not resume: $(cat "$out/shards/shard-2-of-4.json")"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["failed"] == 0 and len(s["targets"]) == 4, s
assert s["skipped"] >= 1, "its first target (done before the cancel) must be verified and skipped"
PY
[[ -f "$out/summary.json" ]] || fail "the merge job wrote no summary.json: $(cat "$out/logs/merge.log")"
diff <(tree_digest "$work/clean") <(tree_digest "$out") >"$work/diff" || fail "Slurm result differs from the clean run: $(head "$work/diff")"
echo "slurm array test: passed in $((SECONDS - start)) s (16 targets, 4 shards, one cancelled and resumed; byte-identical to the clean run)"
