#pragma once
/// @file
/// glTF 2.0 export of a rig: one binary .glb holding the dense target with one morph target per Action Unit (or per
/// source shape, GltfMorphs::Shapes) and, given a recipe, an animation of the morph weights. It plays in three.js (GLTFLoader) and Blender (its glTF importer)
/// as a shape-key animation.
///
/// What the file holds:
///   - one node, one mesh, one primitive: the rig's target (its faces triangulated as Faces::triangulate does:
///     TRIANGLES with u16/u32 indices) or, for a point-cloud target, a POINTS primitive without indices;
///     attributes POSITION and NORMAL (and TEXCOORD_0 when the target has per-vertex texture coordinates, v flipped
///     to glTF's top-left origin); a plain grey, double-sided material for triangle meshes;
///   - one morph target per AU of the rig (rig order), named in mesh.extras.targetNames (three.js and Blender read
///     that). Its POSITION delta is exactly what playback gives with that AU at weight 1 and every other AU at 0,
///     minus the playback frame at rest: both frames come from the CPU reference of a frame (frame_reference.hpp),
///     which evaluates the GPU's formulas on the GPU's quantised data, so export and playback agree. NORMAL deltas
///     are the same difference of the playback normals (glTF renderers add them to the rest normal and renormalise,
///     which is exact at weight 0 and 1 of one AU);
///   - or, with GltfMorphs::Shapes, one morph target per transferred source shape (rig order), named as the source
///     names it (ICT-FaceKit's ARKit-style "jawOpen", "mouthSmile_L"), so that a face tracker's blendshape weights
///     drive the file directly: the delta is playback with that shape at weight 1 (Player::setShapeWeights) minus
///     rest, and a recipe's keyframes hold shape weights (its AU weights through the rig's AU table);
///   - delta accessors are SPARSE where that is smaller than dense: a vertex moves in an AU when its delta exceeds
///     GltfExportOptions::positionEpsilon x the target's bounding-box diagonal (NORMAL: normalEpsilon, unitless);
///     deltas at or below it are written as exactly zero (so sparse and dense files show the same shape). An AU that
///     moves nothing gets an accessor with neither buffer view nor sparse (all zeros, allowed by the spec);
///   - mesh.weights = 0 for every AU;
///   - with a recipe: one animation named after it, one "weights" channel, LINEAR sampler, keyframes at
///     t = k / fps for k = 0 .. floor(duration x fps) (the frames `facsmap animate` writes), each frame's weights
///     evaluated exactly as the playback shader does (auWeightsFromCurves: float Hermite pieces, summed, clamped).
/// Units: glTF is in metres. Coordinates are multiplied by metresPerUnit(rig.units) (or of options.units); the
/// axes are kept as they are (facsmap's faces are +Y up and +Z out of the face, which is glTF's convention too).
/// asset.extras.facsmap records the source units and the scale.

#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/rig.hpp"

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace facsmap {

/// What the morph targets are.
enum class GltfMorphs {
    ActionUnits, ///< one per AU of the rig (recipes and FACS tools)
    Shapes,      ///< one per source shape, under the source's names (trackers that give ARKit-style weights)
};

struct GltfExportOptions {
    GltfMorphs morphs = GltfMorphs::ActionUnits;
    /// Keyframes per second of the animation (with a recipe). In (0, 1000].
    double fps = 30.0;
    /// Units of the rig's coordinates; empty: rig.units.
    std::string units;
    /// A position delta counts as motion above this fraction of the target's bounding-box diagonal. Our choice:
    /// 1e-5 of the face (about 3 um on a 25 cm diagonal, a hundredth of a pixel of a full-screen face) is far below
    /// what a renderer shows, yet it drops the faint far-field motion a global deviation-transfer solve leaves.
    double positionEpsilon = 1.0e-5;
    /// A normal delta (unitless, roughly radians) counts above this.
    double normalEpsilon = 1.0e-4;
    /// Node and mesh name.
    std::string name = "facsmap-face";
    unsigned threads = 0; ///< for the reference frames; 0 = hardware concurrency
};

/// How one morph-target attribute was stored.
struct GltfDeltaStats {
    std::size_t moved = 0;        ///< vertices whose delta exceeds the epsilon
    bool sparse = false;          ///< written as a sparse accessor (or all-zero when moved == 0)
    std::size_t bytes = 0;        ///< bytes of binary data it takes in the file
    std::size_t denseBytes = 0;   ///< what it would take dense (12 per vertex)
    double maxDroppedDelta = 0.0; ///< largest |delta| written as zero (metres for positions)
};

struct GltfExportStats {
    std::size_t vertices = 0;
    std::size_t triangles = 0;                  ///< 0 for a point cloud
    std::vector<std::string> targetNames;       ///< the AUs (or shapes), one morph target each
    std::vector<GltfDeltaStats> positionDeltas; ///< per morph target
    std::vector<GltfDeltaStats> normalDeltas;   ///< per morph target
    std::size_t restNormalFallbacks = 0; ///< vertices with no usable rest normal, written as +Z (zero-area vertices)
    std::size_t animationFrames = 0;     ///< 0 without a recipe
    double metresPerUnit = 1.0;
    std::size_t binaryBytes = 0; ///< the BIN chunk
    std::size_t fileBytes = 0;   ///< the whole .glb
};

/// Metres per unit for a unit name: mm, cm, dm, m, km, in, ft (case-sensitive, as written in landmark files).
/// @throws InvalidInput for an empty or unknown name (the message lists the known ones).
double metresPerUnit(std::string_view units);

/// Writes the rig (and, when `recipe` is not null, its animation) to `file` as binary glTF (.glb), atomically
/// (temporary file, then rename).
/// @throws InvalidInput when the rig has no target vertices, a non-finite coordinate, an inconsistent binding or
///         AU table, a displacement that yields a non-finite frame, unknown units, when the recipe uses an AU the
///         rig lacks, fps is outside (0, 1000], or the file would exceed glTF's 4 GiB binary limit;
///         IoError naming `file` when it cannot be written.
GltfExportStats exportGltf(const std::filesystem::path& file, const Rig& rig, const Recipe* recipe = nullptr,
                           const GltfExportOptions& options = {});

} // namespace facsmap
