#pragma once
/// @file
/// PlaybackRig: a Rig flattened and quantised into exactly the arrays the GPU Player uploads, so the CPU reference
/// (frame_reference.hpp) and the shaders read the SAME numbers. No Vulkan here.
///
/// Per frame (docs/METHOD.md section 4, binding.hpp):
///   AU weights   w_a(t) = clamp(sum of the AU's curves at t, 0, 1)
///   shape weight s_j    = sum over the AU table of weight(a -> j) * w_a
///   template     x_v(t) = x_v + sum_j s_j D_jv,   n_v(t) = normalize(sum over incident triangles of
///                         cross(x_b - x_a, x_c - x_a)) (area weighted; triangles in vertexTriangles order)
///   dense vertex q(t)   = b0 x_a + b1 x_b + b2 x_c + d m(t),  m(t) = normalize(b0 n_a + b1 n_b + b2 n_c)
///                p(t)   = c + w q(t),                with c  = p_rest - w q(0)   (precomputed)
///                n(t)   = normalize(cn + w m(t)),    with cn = n_rest - w m(0)   (precomputed)
/// which is binding.hpp's p_rest + w (q(t) - q(0)) and normalize(n_rest + w (m(t) - m(0))) rearranged so that a
/// frame never reads the rest template per dense vertex.
///
/// Dense record, 7 x 32-bit words (28 bytes) per vertex (the bit layout is gpu_interface.h's, shared with the shaders):
///   [0] template triangle (bits 0-19) | falloff weight w as unorm12 (bits 20-31)
///   [1] b1 as unorm16 (bits 0-15) | b2 as unorm16 (bits 16-31); b0 = 1 - b1 - b2
///   [2] offset d (float), q * offsetScale with q an integer in [-32767, 32767] (the device record holds q as snorm16:
///       gpu_interface.h)
///   [3..5] c (float x, y, z); exactly 0 where w = 1 and the binding reproduces p_rest to within
///          kPlaybackRestTolerance of the template's bounding-box diagonal in every component (what is left there is
///          float rounding and the barycentrics' quantisation): such a vertex's rest position is q(0), its frame q(t),
///          and the device stores no rest word for it (engine/playback's RigAsset)
///   [6] cn / 2 as snorm 10-10-10 (x bits 0-9, y 10-19, z 20-29), cn's components lie in [-2, 2]
/// Quantisation is OUR choice: barycentrics to 1/65535 (sub-micron on centimetre-sized triangles), the falloff to
/// 1/4095, the offset to 1/32767 of the rig's largest |d| (half a step: 1.7 microns on the Lee Perry-Smith head, whose
/// largest offset is 11 cm; at rest c takes the rounding up exactly, so only the offset's motion, the rounding times the
/// normal's rotation, sees it), the rest-normal term to
/// ~1/256 (the packed output normal is 10-bit anyway), a bound vertex's rest residual c to 0 when it is under 1e-5 of
/// the template's size (5 microns on a 50 cm head box).

#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/gpu_interface.h"
#include "facsmap/rig/rig.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

inline constexpr std::uint32_t kPlaybackRecordWords = FACSMAP_RECORD_WORDS;
inline constexpr std::uint32_t kPlaybackMaxTriangles = FACSMAP_RECORD_MAX_TRIANGLES;
inline constexpr std::uint32_t kPlaybackWeightMax = FACSMAP_RECORD_WEIGHT_MAX;
/// A fully bound vertex's rest residual c is stored as 0 when no component exceeds this fraction of the template's
/// bounding-box diagonal (see the record layout above).
inline constexpr double kPlaybackRestTolerance = 1e-5;

/// Packs a vector with components in [-1, 1] as snorm 10-10-10-2 (VK_FORMAT_A2B10G10R10_SNORM_PACK32 order, w = 0).
/// Rounds to nearest, exactly as the shaders do.
std::uint32_t packSnorm10(float x, float y, float z);
/// Inverse of packSnorm10 (each component max(q / 511, -1)).
void unpackSnorm10(std::uint32_t packed, float& x, float& y, float& z);
/// The largest |q| of an offset quantised as snorm16: d = q * PlaybackRig::offsetScale.
inline constexpr std::int32_t kPlaybackOffsetMax = 32767;
/// An offset's snorm16 step q of `scale` (round to nearest, half away from zero), as the device record holds it.
std::int32_t quantiseOffset(float d, float scale);

struct PlaybackRig {
    std::uint32_t templateVertices = 0;
    std::uint32_t shapeCount = 0;
    std::vector<std::string> auNames;                 ///< the rig's AUs, in rig order (curves refer to these indices)
    std::vector<std::string> shapeNames;              ///< the source's shapes, in rig order
    std::vector<float> restTemplate;                  ///< 3 per template vertex
    std::vector<float> displacements;                 ///< shapeCount x templateVertices x 3, shape after shape
    std::vector<std::uint32_t> triangles;             ///< 3 template vertex indices per binding triangle
    std::vector<std::uint32_t> vertexTriangleOffsets; ///< templateVertices + 1 (CSR)
    std::vector<std::uint32_t> vertexTriangles;       ///< incident triangles of each template vertex, ascending
    std::vector<std::uint32_t> shapeAuOffsets;        ///< shapeCount + 1 (CSR): the AU table transposed, per shape
    std::vector<std::uint32_t> shapeAus;              ///< AU index of each entry
    std::vector<float> shapeAuWeights;                ///< weight of each entry
    std::uint32_t denseVertices = 0;
    std::vector<std::uint32_t> records; ///< kPlaybackRecordWords per dense vertex (see the file comment)
    /// The offsets' quantisation step: the largest |d| of the binding / 32767 (1 when every offset is 0).
    float offsetScale = 1.0f;

    std::uint32_t auCount() const { return static_cast<std::uint32_t>(auNames.size()); }
    /// True when dense vertex i has falloff weight 0: it never moves, its rest frame is its every frame.
    bool isStatic(std::uint32_t i) const {
        return FACSMAP_RECORD_WEIGHT_Q(records[std::size_t{kPlaybackRecordWords} * i]) == 0;
    }
    /// Bytes of everything above (what a player uploads).
    std::size_t bytes() const;
};

/// Flattens and quantises `rig`. Rest normals of the target: its own normals if it has them, else area-weighted
/// vertex normals of its triangulated faces, else (point cloud) m(0).
/// @throws InvalidInput when the rig is inconsistent (sizes, indices out of range), has more than 2^18 binding
///         triangles, a weight or barycentric outside [0, 1], or a non-finite offset.
PlaybackRig buildPlaybackRig(const Rig& rig, unsigned threads = 0);

/// One recipe's curves sorted by AU for the GPU: curve c of AU a is curves[24 (offsets[a] + c) ...].
struct PlaybackCurves {
    std::vector<float> curves;          ///< FACSMAP_CURVE_FLOATS (24, a CurveSegments) per event
    std::vector<std::uint32_t> offsets; ///< auCount + 1
};

/// Sorts packed curves (recipe.hpp packRecipe) by AU, keeping event order within an AU.
/// @throws InvalidInput when a curve names an AU index >= auCount.
PlaybackCurves sortCurvesByAu(std::span<const PackedCurve> packed, std::uint32_t auCount);

/// The CPU reference of the template normals of a frame (frame_reference.hpp): area-weighted unit vertex normals over the CSR incident-triangle lists (zero for a vertex with no area).
std::vector<float> templateNormals(const PlaybackRig& rig, std::span<const float> positions, unsigned threads = 0);

} // namespace facsmap
