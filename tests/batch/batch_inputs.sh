#!/usr/bin/env bash
# Inputs of the batch tests, made from ../shared/data: a source of 12 ICT-FaceKit expressions (links into the data,
# so nothing is copied) and N targets made by `facsmap ict-identity` (seeds 1..N, ICT's vertex order, so ICT's
# landmark file applies). Source this file, then:
#   batch_inputs DIR N FACSMAP DATA SOURCE_TREE   writes DIR/source/, DIR/targets/t<k>.obj, DIR/manifest.json with
#                                                 jobs transfer, render (happiness and a stimulus at their peaks,
#                                                 64x64) and export
batch_inputs() {
  local dir="$1" count="$2" facsmap="$3" data="$4" tree="$5" k shape
  mkdir -p "$dir/source/shapes" "$dir/targets"
  for shape in jawOpen mouthSmile_L mouthSmile_R browInnerUp_L browInnerUp_R eyeBlink_L eyeBlink_R \
    cheekSquint_L cheekSquint_R mouthFrown_L mouthFrown_R noseSneer_L; do
    ln -sf "$data/ict-facekit/expressions/$shape.obj" "$dir/source/shapes/$shape.obj"
  done
  "$facsmap" stimuli --count 1 --seed 7 --aus AU12,AU6,AU45 --out "$dir/stimuli" >/dev/null
  local targets=""
  for ((k = 1; k <= count; k++)); do
    "$facsmap" ict-identity --data "$data" --seed "$k" --modes 10 --out "$dir/targets/t$k.obj" >/dev/null
    targets+="${targets:+,}{\"id\": \"t$k\", \"mesh\": \"targets/t$k.obj\", \"landmarks\": \"$tree/data/landmarks/ict_neutral.json\"}"
  done
  cat >"$dir/manifest.json" <<JSON
{"source": {"neutral": "$data/ict-facekit/generic_neutral_mesh.obj", "shapes": "source/shapes",
            "landmarks": "$tree/data/landmarks/ict_neutral.json", "region": "0-11247"},
 "targets": [$targets],
 "jobs": ["transfer",
          {"render": {"recipes": ["happiness"], "stimuli": "stimuli", "size": "64x64", "peak": true}},
          {"export": {"recipe": "happiness"}}]}
JSON
}

# tree_digest DIR: one line per file under DIR (path and md5), except the per-run shard summaries, logs and scripts.
tree_digest() {
  (cd "$1" && find . -type f ! -path './shards/*' ! -path './logs/*' ! -name '*.sbatch' -print0 | sort -z |
    xargs -0 md5sum)
}
