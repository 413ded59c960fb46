#pragma once
/// @file
/// PlayerVertexFormat::PositionNormalCompact, 8 bytes a dense vertex (the bit layout is gpu_interface.h's): positions
/// as unorm16 over a box that holds every frame the rig can make, normals as 16-bit octahedral vectors. The CPU
/// reference of the map shader's packing (shaders/player_map.glsl packs in the same operation order) and its
/// decoding, for tests, downloads and hosts that read such frames.
///
/// Quantisation budget against the float frame (docs/METHOD.md section 4):
///   position: half a step, extent / 65535 / 2, in each component (2.6 microns on the 34 cm box of the ICT
///             skin with all its expressions), plus the float rounding of the frame itself;
///   normal:   at most 0.95 degrees, mean 0.34 (16-bit octahedral; the packed format's snorm 10-10-10 is at most
///             0.16 degrees).
/// The box is conservative, not tight: what any shape weights in [0, max(1, sum of the AU table's |weights|)] can
/// do to the template corners, plus the normal offset |d| in every direction, so no frame ever clamps.

#include "facsmap/rig/playback_rig.hpp"

#include <cstdint>

namespace facsmap {

/// p = origin + q * step per axis, q in [0, 65535].
struct PositionBox {
    float origin[3] = {0.0f, 0.0f, 0.0f};
    float extent[3] = {1.0f, 1.0f, 1.0f}; ///< > 0 on every axis
    /// What a position's offset from the origin is multiplied by before rounding (65535 / extent).
    float scale(int axis) const { return FACSMAP_COMPACT_POSITION_MAX / extent[axis]; }
    /// The size of one quantisation step (extent / 65535).
    float step(int axis) const { return extent[axis] / FACSMAP_COMPACT_POSITION_MAX; }
};

/// The box of every frame `rig` can make (see the file comment): per dense vertex with falloff weight w,
/// c + w (the corners' range widened by their reach and |d|); a still vertex's c. An axis with no extent gets
/// 1e-6 of the largest one (or 1 when the rig is a single point).
PositionBox positionBox(const PlaybackRig& rig);

/// Packs a position and a unit (or zero) normal as two words.
void packCompactVertex(const float position[3], const float normal[3], const PositionBox& box, std::uint32_t out[2]);
/// Decodes two words; the normal comes back unit length.
void unpackCompactVertex(const std::uint32_t words[2], const PositionBox& box, float position[3], float normal[3]);

/// The octahedral normal alone (16 bits, gpu_interface.h) and back.
std::uint32_t packOctahedral(float x, float y, float z);
void unpackOctahedral(std::uint32_t bits, float& x, float& y, float& z);

} // namespace facsmap
