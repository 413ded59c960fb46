#pragma once
/// @file
/// A rig whose dense target is made by sampling a template's surface: for benchmarks and tests of playback at any
/// density (100k ... 4M points) without a binding search. Every sample is bound EXACTLY by construction: a triangle
/// picked by area, random barycentrics, a signed offset along the interpolated area-weighted vertex normal, and the
/// rest position is that binding's q(0). The target is a point cloud (no faces, no normals).

#include "facsmap/solver/rig.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

struct SampledRigOptions {
    std::size_t densePoints = 100'000;
    std::uint64_t seed = 1;
    /// Offsets are uniform in [-maxOffset, maxOffset] times the template's mean edge length.
    double maxOffset = 0.25;
    /// Fraction of points with a falloff weight uniform in (0, 1); the others follow fully (weight 1)...
    double fadedFraction = 0.0;
    /// ... except this fraction, which does not move at all (weight 0), in runs of `staticRun` consecutive points
    /// so that whole blocks of them can be skipped, as in a scanned bust's neck and back of the head.
    double staticFraction = 0.0;
    std::size_t staticRun = 4096;
};

/// Samples `options.densePoints` points on `templateMesh` (its faces triangulated) and returns the rig binding them,
/// with the template as the conformed template, the given shapes and AU table.
/// @throws InvalidInput when the template has no faces or no area, a displacement set does not match it, or the
///         fractions are outside [0, 1].
Rig makeSampledRig(const Mesh& templateMesh, std::span<const std::string> shapeNames,
                   std::span<const Positions> shapeDisplacements, std::span<const ActionUnit> actionUnits,
                   const SampledRigOptions& options);

} // namespace facsmap
