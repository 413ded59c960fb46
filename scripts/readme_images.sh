#!/usr/bin/env bash
# Builds the images README.md shows (docs/images/): the six built-in expressions at peak, rendered headless by
# `facsmap render`, on three real targets made from ../shared/data:
#   - an ICT-FaceKit identity (ICT neutral + its 10 identity modes, weights drawn with seed 0; `facsmap ict-identity`),
#   - the Lee Perry-Smith head scan,
#   - the MakeHuman base mesh (its skin, vertices 0..13379, cut from the full body; landmark indices stay valid),
# each rig made by `facsmap transfer` from ICT-FaceKit's 35 expressions (the two scans also with no landmark file:
# automatic landmarks on the source and the target). Plus one contact sheet of every AU on the
# Lee Perry-Smith head, the `facsmap conform` fit-error figure of the same head, the landmarks `facsmap landmarks`
# finds on Lee Perry-Smith and MakeHuman, and a 1M-point cloud drawn by the compute rasteriser.
# Usage: scripts/readme_images.sh [BUILD_DIR [DATA_DIR]]   (defaults: build, ../shared/data)
# Runs on a CPU-only machine (lavapipe) in a few minutes; the intermediate rigs go to a temporary directory.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
data="${2:-$root/../shared/data}"
facsmap="$build/samples/facsmap"
images="$root/docs/images"
landmarks="$root/data/landmarks"
ict="$data/ict-facekit"
[[ -x "$facsmap" ]] || { echo "readme_images.sh: $facsmap not built" >&2; exit 1; }
[[ -d "$ict" ]] || { echo "readme_images.sh: $ict not found" >&2; exit 1; }

# FACSMAP_README_WORK=DIR keeps the rigs and renders there (to look at them); by default a temporary directory.
if [[ -n "${FACSMAP_README_WORK:-}" ]]; then
    work="$FACSMAP_README_WORK"
    mkdir -p "$work"
else
    work="$(mktemp -d)"
    trap 'rm -rf "$work"' EXIT
fi
mkdir -p "$images"

source_args=(--source-neutral "$ict/generic_neutral_mesh.obj" --source-shapes "$ict/expressions"
             --source-landmarks "$landmarks/ict_neutral.json" --template-region 0-11247)
expressions=happiness,sadness,surprise,fear,anger,disgust

# transfer NAME TARGET_MESH TARGET_LANDMARKS: a rig in $work/NAME
transfer() {
    echo "== transfer onto $1"
    "$facsmap" transfer "${source_args[@]}" --target "$2" --target-landmarks "$3" --out "$work/$1" >/dev/null
}
# row NAME: the six expressions at peak, 256x256 each, in one row -> docs/images/expressions_NAME.png
row() {
    echo "== render $1"
    "$facsmap" render "$work/$1/rig.facsrig" --contact-sheet --recipe "$expressions" --columns 6 --size 256x256 \
        --background 255,255,255 --out "$work/$1/sheet" >/dev/null
    cp "$work/$1/sheet/contact_sheet.png" "$images/expressions_$1.png"
}

"$facsmap" ict-identity --data "$data" --modes 10 --seed 0 --out "$work/ict_identity.obj" >/dev/null
transfer ict_identity "$work/ict_identity.obj" "$landmarks/ict_neutral.json"
row ict_identity

transfer lee_perry_smith "$data/lee-perry-smith-head/head.OBJ" "$landmarks/lee_perry_smith_head.json"
row lee_perry_smith

# MakeHuman's skin: the first 13,380 vertices and the faces entirely among them (texture indices dropped), so the
# landmark file's vertex indices (all in the skin) stay valid.
awk 'BEGIN { n = 0 }
     /^v / { if (n < 13380) print; n++; next }
     /^f / { out = "f"; ok = 1
             for (i = 2; i <= NF; i++) { split($i, p, "/"); if (p[1] + 0 > 13380) { ok = 0; break } out = out " " p[1] }
             if (ok) print out }' "$data/makehuman-cc0/base.obj" > "$work/makehuman_skin.obj"
transfer makehuman "$work/makehuman_skin.obj" "$landmarks/makehuman_base.json"
row makehuman

# The same two scans with no landmark file at all: `transfer` finds the source's landmarks (ICT-FaceKit's face on its
# neutral) and the target's (the template on the scan); the rows should look like the hand-labelled ones above.
transfer_auto() {
    echo "== transfer onto $1 with automatic landmarks"
    "$facsmap" transfer --source-neutral "$ict/generic_neutral_mesh.obj" --source-shapes "$ict/expressions" \
        --template-region 0-11247 --data "$data" --target "$2" --out "$work/$1" >/dev/null
}
transfer_auto lee_perry_smith_auto "$data/lee-perry-smith-head/head.OBJ"
row lee_perry_smith_auto
transfer_auto makehuman_auto "$work/makehuman_skin.obj"
row makehuman_auto

echo "== contact sheet of every AU (Lee Perry-Smith)"
"$facsmap" render "$work/lee_perry_smith/rig.facsrig" --contact-sheet --columns 8 --size 160x160 \
    --background 255,255,255 --out "$work/lee_perry_smith/aus" >/dev/null
cp "$work/lee_perry_smith/aus/contact_sheet.png" "$images/aus_lee_perry_smith.png"

echo "== conform fit error (Lee Perry-Smith)"
"$facsmap" conform --template "$ict/generic_neutral_mesh.obj" --template-landmarks "$landmarks/ict_neutral.json" \
    --template-region 0-11247 --target "$data/lee-perry-smith-head/head.OBJ" \
    --target-landmarks "$landmarks/lee_perry_smith_head.json" --out "$work/conform" >/dev/null
cp "$work/conform/error.png" "$images/fit_error_lee_perry_smith.png"

echo "== automatic landmarks (Lee Perry-Smith, MakeHuman: no landmark file given)"
"$facsmap" landmarks "$data/lee-perry-smith-head/head.OBJ" --data "$data" --units m \
    --out "$work/landmarks/lee_perry_smith.json" >/dev/null
cp "$work/landmarks/lee_perry_smith.png" "$images/landmarks_lee_perry_smith.png"
"$facsmap" landmarks "$data/makehuman-cc0/base.obj" --target-region 0-13379 --data "$data" --units dm \
    --out "$work/landmarks/makehuman.json" >/dev/null
cp "$work/landmarks/makehuman.png" "$images/landmarks_makehuman.png"

echo "== 1M points by the compute rasteriser (the last frame of the render bench's dense-1M-1024 case)"
FACSMAP_RENDER_CASES=dense-1M-1024 FACSMAP_BENCH_RENDER_PNG="$work" "$facsmap" bench render --quick --data "$data" \
    >/dev/null
cp "$work/dense-1M-1024.png" "$images/compute_raster_1M_points.png"

# Smaller files where optipng is installed (lossless); the images are valid without it.
if command -v optipng >/dev/null; then
    optipng -quiet -o2 "$images"/*.png
fi
ls -l "$images"
