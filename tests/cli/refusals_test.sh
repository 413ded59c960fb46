#!/usr/bin/env bash
# Runs every entry of the refusal catalogue, docs/refusals.md: each row's command must exit 1 with exactly one line on
# stderr matching the row's message (an extended regular expression, matched case-sensitively), and leave no output
# ($OUT must not exist afterwards, nothing partial beside it). The bad inputs are made here. The catalogue is the
# test's data, so a refusal documented there is a refusal tested.
# Usage: refusals_test.sh FACSMAP SOURCE_TREE WORK [--print]   (--print: show each row's actual message, check none)
set -euo pipefail
facsmap="$1" tree="$2" work="$3" print="${4:-}"
data="${FACSMAP_DATA:-$tree/../shared/data}"
[[ -d "$data/ict-facekit" ]] || { echo "FAIL: shared data not found at $data" >&2; exit 1; }
rm -rf "$work" && mkdir -p "$work/bad"
BAD="$work/bad" OUT="$work/out" DATA="$data" TREE="$tree"
ICT="$data/ict-facekit/generic_neutral_mesh.obj" LM="$tree/data/landmarks/ict_neutral.json"

# The bad inputs of the catalogue.
b="$BAD"
printf 'v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n' >"$b/nan.obj"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n' >"$b/index.obj"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n' >"$b/short_face.obj"
printf 'v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n' >"$b/number.obj"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 1 2\n' >"$b/repeated.obj"
printf 'plx\nformat ascii 1.0\nend_header\n' >"$b/magic.ply"
printf 'ply\nformat binary_middle_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n' >"$b/format.ply"
printf 'ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n0123456789' >"$b/truncated.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nproperty float z\nend_header\n0 0\n' >"$b/no_x.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n' >"$b/face_range.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\ninf 0 0\n0 1 0\n' >"$b/inf.ply"
printf '{"landmarks": ' >"$b/malformed.json"
printf '{"units": "cm"}\n' >"$b/no_landmarks.json"
printf '{"landmarks": {"chin": 5}}\n' >"$b/entry.json"
printf '{"landmarks": {"chin": {"vertex": 99999999}}}\n' >"$b/range.json"
printf '{"landmarks": {"chin": {"position": [1e999, 0, 0]}}}\n' >"$b/overflow.json"
printf '{"landmarks": {"chin": {"vertex": 10}}}\n' >"$b/one_landmark.json"
printf '{"aus": {"AU12": {"onset": 0, "amplitude": 1, "peak": 0.5, "offset": 1, "speed": 2}}}\n' >"$b/recipe_key.json"
printf '{"aus": {"AU99": {"onset": 0, "amplitude": 1, "peak": 0.5, "offset": 1}}}\n' >"$b/recipe_au.json"
printf '{"aus": {"AU12": {"onset": 0, "amplitude": 1, "peak": 1e999, "offset": 1}}}\n' >"$b/recipe_overflow.json"
printf '{"aus": {"AU12": {"onset": 0.6, "amplitude": 1, "peak": 0.5, "offset": 1}}}\n' >"$b/recipe_order.json"
printf '{"source": {"neutral": "n.obj", "colour": 1}, "targets": [], "jobs": []}\n' >"$b/manifest_key.json"
printf '{"source": {"neutral": "n.obj"}, "targets": [' >"$b/manifest_malformed.json"
printf '{"source": {"neutral": "n.obj", "shapes": "s", "landmarks": "l.json"}, "targets": [{"id": "a", "mesh": "a.obj", "landmarks": "a.json"}], "jobs": ["transfer"]}\n' >"$b/manifest_ok.json"
"$facsmap" ict-identity --data "$data" --seed 3 --modes 10 --out "$b/t.obj" >/dev/null
mkdir -p "$b/shapes_other"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n' >"$b/shapes_other/jawOpen.obj"
"$facsmap" transfer --source-neutral "$ICT" --source-shapes "$data/ict-facekit/expressions/jawOpen.obj" \
  --source-landmarks "$LM" --template-region 0-11247 --target "$b/t.obj" --target-landmarks "$LM" \
  --out "$work/good" >/dev/null 2>&1 || { echo "FAIL: the good transfer for the rig entries failed" >&2; exit 1; }
RIG="$work/good/rig.facsrig"
echo "not a rig" >"$b/magic.facsrig"
head -c 100 "$RIG" >"$b/truncated.facsrig"
cp "$RIG" "$b/checksum.facsrig"
printf '\x55' | dd of="$b/checksum.facsrig" bs=1 seek=200 conv=notrunc status=none
cp "$RIG" "$b/version.facsrig"
printf '\x01' | dd of="$b/version.facsrig" bs=1 seek=8 conv=notrunc status=none
touch "$b/a_file"
# A flat 21 x 21 grid: a mesh with no face on it.
awk 'BEGIN { for (y = 0; y <= 20; ++y) for (x = 0; x <= 20; ++x) print "v", x, y, 0;
             for (y = 0; y < 20; ++y) for (x = 0; x < 20; ++x) { a = y * 21 + x + 1; print "f", a, a + 1, a + 22, a + 21 } }' \
  >"$b/grid.obj"
SRC="--source-neutral $ICT --source-shapes $data/ict-facekit/expressions/jawOpen.obj --source-landmarks $LM --template-region 0-11247"
CONFORM="conform --template $ICT --template-landmarks $LM --template-region 0-11247 --target $b/t.obj"

rows=0 failed=0
while IFS= read -r line; do
  # | id | reader | what is wrong | `command` | `message` |
  [[ "$line" =~ ^\|\ ([a-z0-9-]+)\ \|.*\|\ \`([^\`]+)\`\ \|\ \`([^\`]+)\`\ \|$ ]] || continue
  id="${BASH_REMATCH[1]}" command="${BASH_REMATCH[2]}" message="${BASH_REMATCH[3]}"
  rows=$((rows + 1))
  rm -rf "$OUT" "$OUT.glb"
  rc=0
  eval "\"\$facsmap\" $command" >/dev/null 2>"$work/err" || rc=$?
  got="$(cat "$work/err")"
  if [[ -n "$print" ]]; then
    printf '%s (exit %s): %s\n' "$id" "$rc" "$got"
    continue
  fi
  problem=""
  [[ $rc -eq 1 ]] || problem="exit $rc, expected 1"
  [[ $(wc -l <"$work/err") -eq 1 ]] || problem="${problem:+$problem; }$(wc -l <"$work/err") lines on stderr"
  grep -Eq -- "$message" "$work/err" || problem="${problem:+$problem; }the message does not match /$message/"
  [[ ! -e "$OUT" && ! -e "$OUT.glb" && -z "$(find "$work" -maxdepth 1 -name '.out*' -print)" ]] ||
    problem="${problem:+$problem; }output left behind"
  if [[ -n "$problem" ]]; then
    echo "FAIL $id: $problem: $got" >&2
    failed=$((failed + 1))
  fi
done <"$tree/docs/refusals.md"
[[ $rows -ge 30 ]] || { echo "FAIL: only $rows catalogue rows read from docs/refusals.md" >&2; exit 1; }
[[ $failed -eq 0 ]] || { echo "FAIL: $failed of $rows refusals differ from docs/refusals.md" >&2; exit 1; }
echo "refusals: all $rows catalogue entries refused as documented" >&2
