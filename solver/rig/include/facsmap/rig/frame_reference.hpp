#pragma once
/// @file
/// The CPU reference of one playback frame: the formulas of playback_rig.hpp evaluated in float, in the same
/// operation order as the Player's shaders, over the same quantised data. The tests compare GPU frames against it;
/// the playback benchmark times it as the CPU peer. Multithreaded over fixed contiguous chunks (every output
/// written by one thread, no reductions across threads), so the result does not depend on the thread count.

#include "facsmap/rig/playback_rig.hpp"

#include <span>
#include <vector>

namespace facsmap {

/// AU weights at time t from curves sorted by AU: clamp(sum of evaluateSegments, 0, 1) per AU.
std::vector<float> auWeightsFromCurves(const PlaybackCurves& curves, float t);

/// A host's AU or shape weights as the Player uses them (Player::setAuWeights, setShapeWeights): clamped to [0, 1].
std::vector<float> clampedWeights(std::span<const float> weights);

/// Shape weights from AU weights through the rig's AU table (PlaybackRig::shapeAu*).
/// @throws InvalidInput when auWeights.size() != rig.auCount().
std::vector<float> shapeWeightsFromAus(const PlaybackRig& rig, std::span<const float> auWeights);

/// The deformed template of one frame: positions x(t) and unit area-weighted vertex normals n(t), 3 floats each.
struct TemplateFrame {
    std::vector<float> positions;
    std::vector<float> normals;
};

/// x(t) = x + sum_j s_j D_j (shapes with weight 0 skipped) and its normals.
/// @throws InvalidInput when shapeWeights.size() != rig.shapeCount.
TemplateFrame templateFrame(const PlaybackRig& rig, std::span<const float> shapeWeights, unsigned threads = 0);

/// Dense positions and normals, 3 floats per vertex each.
struct DenseFrame {
    std::vector<float> positions;
    std::vector<float> normals;
};

/// Maps every dense vertex through its record (playback_rig.hpp) with the deformed template.
/// @throws InvalidInput when the template frame does not match the rig.
DenseFrame mapDense(const PlaybackRig& rig, const TemplateFrame& deformed, unsigned threads = 0);

/// The whole frame from shape weights: templateFrame then mapDense.
/// @throws InvalidInput as templateFrame.
DenseFrame referenceFrame(const PlaybackRig& rig, std::span<const float> shapeWeights, unsigned threads = 0);

} // namespace facsmap
