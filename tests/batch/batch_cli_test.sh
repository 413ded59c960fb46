#!/usr/bin/env bash
# `facsmap batch` and `facsmap stimuli` as a user runs them, on real faces (ICT-FaceKit identities):
#  - stimuli: reproducible (the same seed gives the same bytes; trials K.. of a second run equal those of one run)
#  - one clean run of 3 targets plus a target whose mesh is missing: that one is recorded as failed with its reason,
#    the others complete, the exit status is non-zero;
#  - a rerun skips every verified job; a damaged output (a truncated shape) reruns exactly that target's jobs;
#  - two shards plus --merge give the same files, byte for byte, as the unsharded run;
#  - bad shards and manifests are refused with one line naming them.
# Usage: batch_cli_test.sh FACSMAP SOURCE_TREE WORK
set -euo pipefail
facsmap="$1" tree="$2" work="$3"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$here/batch_inputs.sh"
data="${FACSMAP_DATA:-$tree/../shared/data}"
[[ -d "$data/ict-facekit" ]] || { echo "FAIL: shared data not found at $data" >&2; exit 1; }
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }

# Stimuli: the same bytes every time; trials 5..9 alone equal trials 5..9 of a run of 0..9.
"$facsmap" stimuli --count 10 --seed 42 --out "$work/stim_a" >/dev/null
"$facsmap" stimuli --count 10 --seed 42 --out "$work/stim_b" >/dev/null
"$facsmap" stimuli --count 5 --first 5 --seed 42 --out "$work/stim_c" >/dev/null
diff -r "$work/stim_a" "$work/stim_b" >/dev/null || fail "stimuli of one seed differ between runs"
cmp "$work/stim_a/stimulus_000007.json" "$work/stim_c/stimulus_000007.json" || fail "trial 7 depends on --first"
[[ $(grep -c '^7,' "$work/stim_a/trials.csv") -ge 1 ]] || fail "trials.csv has no row of trial 7"
"$facsmap" stimuli --count 10 --seed 43 --out "$work/stim_d" >/dev/null
cmp -s "$work/stim_a/stimulus_000003.json" "$work/stim_d/stimulus_000003.json" && fail "seed 43 made seed 42's trial"
if "$facsmap" stimuli --count 3 --seed 1 --aus AU12,AU99 --out "$work/stim_bad" 2>"$work/err"; then
  fail "an unknown AU was accepted"
fi
grep -q "AU99" "$work/err" || fail "the unknown AU is not named: $(cat "$work/err")"
[[ ! -e "$work/stim_bad" ]] || fail "a refused stimuli run left output"

batch_inputs "$work/in" 3 "$facsmap" "$data" "$tree"
# A fourth target whose mesh does not exist: recorded, the shard goes on.
python3 - "$work/in/manifest.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
m["targets"].insert(1, {"id": "missing", "mesh": "targets/none.obj", "landmarks": m["targets"][0]["landmarks"]})
json.dump(m, open(sys.argv[1], "w"), indent=1)
PY
m="$work/in/manifest.json"

set +e
"$facsmap" batch "$m" --out "$work/clean" --threads 2 >"$work/clean.out" 2>"$work/clean.err"
rc=$?
set -e
[[ $rc -ne 0 ]] || fail "a batch with a failed target exited 0"
grep -q "1 of 4 targets" "$work/clean.err" || fail "the exit message does not count the failure: $(tail -1 "$work/clean.err")"
python3 - "$work/clean/summary.json" <<'PY' || fail "summary.json is not what the run did"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["targets_ok"] == 3 and s["targets_failed"] == 1, s
bad = [t for t in s["targets"] if t["status"] == "failed"]
assert bad[0]["id"] == "missing" and "none.obj" in bad[0]["reason"], bad
PY
for k in 1 2 3; do
  for f in rig.facsrig conformed.obj report.json done.json t$k.glb render/happiness/frame_00000.png \
    render/stimulus_000000/frame_00000.png shapes/jawOpen.obj; do
    [[ -f "$work/clean/t$k/$f" ]] || fail "t$k/$f was not written"
  done
done
grep -q '"seconds"' "$work/clean/t1/report.json" && fail "a batch report carries timings (outputs must not depend on the run)"
# Targets of one triangle template share one factorisation and one prepared source (ICT's quads are split along each
# target's own shorter diagonal, so its systems differ from target to target), and a shared one gives the same bits
# as the plain `transfer` command, which factors its own.
mkdir -p "$work/in/shapes_tri"
python3 - "$data/ict-facekit/generic_neutral_mesh.obj" "$work/in/neutral_tri.obj" "$work/in/source/shapes" \
  "$work/in/shapes_tri" <<'PY'
import os, sys
def triangulate(path, to):
    with open(path) as src, open(to, "w") as out:
        for line in src:
            f = line.split()
            if f and f[0] == "f" and len(f) > 4:
                for k in range(2, len(f) - 1):
                    out.write("f %s %s %s\n" % (f[1], f[k], f[k + 1]))
            else:
                out.write(line)
triangulate(sys.argv[1], sys.argv[2])
for name in os.listdir(sys.argv[3]):
    triangulate(os.path.join(sys.argv[3], name), os.path.join(sys.argv[4], name))
PY
python3 - "$work/in/manifest.json" "$work/in/manifest_tri.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
m["source"]["neutral"] = "neutral_tri.obj"
m["source"]["shapes"] = "shapes_tri"
m["targets"] = [t for t in m["targets"] if t["id"] != "missing"]
m["jobs"] = ["transfer"]
json.dump(m, open(sys.argv[2], "w"), indent=1)
PY
"$facsmap" batch "$work/in/manifest_tri.json" --out "$work/tri" >"$work/tri.out" 2>&1 ||
  fail "the triangle-template batch failed: $(tail -3 "$work/tri.out")"
grep -q "transfer factorisations 1 built, 2 shared; source transforms 1 built, 2 shared" "$work/tri.out" ||
  fail "the transfers of one triangle template did not share: $(grep factorisations "$work/tri.out")"
"$facsmap" transfer --source-neutral "$work/in/neutral_tri.obj" \
  --source-shapes "$work/in/shapes_tri" --source-landmarks "$tree/data/landmarks/ict_neutral.json" \
  --template-region 0-11247 --target "$work/in/targets/t3.obj" \
  --target-landmarks "$tree/data/landmarks/ict_neutral.json" --out "$work/plain_t3" >/dev/null 2>&1 ||
  fail "the plain transfer of t3 failed"
cmp "$work/plain_t3/rig.facsrig" "$work/tri/t3/rig.facsrig" || fail "the batch's shared factorisation changed t3's rig"

# Rerun: everything verified and skipped.
"$facsmap" batch "$m" --out "$work/clean" >"$work/rerun.out" 2>&1 && fail "the rerun with a failed target exited 0"
[[ $(grep -c ': transfer skipped' "$work/rerun.out") -eq 3 ]] || fail "the rerun did not skip the 3 transfers: $(cat "$work/rerun.out")"
[[ $(grep -c ': render skipped' "$work/rerun.out") -eq 3 ]] || fail "the rerun did not skip the 3 renders"

# A damaged output reruns that target only, and the result is whole again.
before="$(tree_digest "$work/clean")"
truncate -s 100 "$work/clean/t2/shapes/jawOpen.obj"
"$facsmap" batch "$m" --out "$work/clean" >"$work/repair.out" 2>&1 || true
grep -q 't2: transfer done' "$work/repair.out" || fail "the damaged target was not redone: $(cat "$work/repair.out")"
grep -q 't1: transfer skipped' "$work/repair.out" || fail "an intact target was redone"
[[ "$(tree_digest "$work/clean")" == "$before" ]] || fail "the repaired outputs differ from the first run's"

# Two shards and a merge: the same bytes as the unsharded run.
"$facsmap" batch "$m" --out "$work/sharded" --shard 0/2 --threads 1 >/dev/null 2>&1 || fail "shard 0/2 failed"
"$facsmap" batch "$m" --out "$work/sharded" --shard 1/2 --threads 1 >/dev/null 2>&1 && fail "shard 1/2 (holds 'missing') exited 0"
"$facsmap" batch "$m" --out "$work/sharded" --merge 2 >/dev/null 2>&1 && fail "the merge of a run with a failure exited 0"
diff <(tree_digest "$work/clean") <(tree_digest "$work/sharded") || fail "sharded + merged differs from the unsharded run"

# Refusals: one line naming what is wrong, nothing written.
refused() {
  local pattern="$1"
  shift
  if "$facsmap" "$@" >/dev/null 2>"$work/err"; then fail "accepted: $*"; fi
  [[ $(wc -l <"$work/err") -eq 1 ]] && grep -q -- "$pattern" "$work/err" || fail "$* : expected one line /$pattern/, got: $(cat "$work/err")"
}
refused "--shard 2/2" batch "$m" --out "$work/x" --shard 2/2
echo '{"source": {}, "targets": []}' >"$work/bad.json"
refused "bad.json: \"source\": missing \"neutral\"" batch "$work/bad.json" --out "$work/x"
refused "shard-0-of-3.json: missing: that shard has not finished" batch "$m" --out "$work/clean" --merge 3
[[ ! -e "$work/x" ]] || fail "a refused batch left output"

# --emit slurm writes the two scripts and says how to submit them.
"$facsmap" batch "$m" --out "$work/slurm" --emit slurm --shards 3 --cpus-per-task 1 >"$work/emit.out"
grep -q -- "--array=0-2" "$work/slurm/batch.sbatch" || fail "no job array in batch.sbatch"
grep -q -- "--merge 3" "$work/slurm/merge.sbatch" || fail "merge.sbatch does not merge 3 shards"
bash -n "$work/slurm/batch.sbatch" || fail "batch.sbatch is not valid bash"
grep -q "sbatch --dependency=afterany" "$work/emit.out" || fail "--emit does not say how to submit"
echo "batch CLI: all checks passed"
