#pragma once
// Private: the 1-ring transform fit of several AUs at once, one AU per vector lane (the per-AU path of deviation
// transfer). The AUs of a lane group share everything but their deformed positions: the neutral's rings, inverses
// and normal columns are broadcast, and each lane does exactly the scalar fit's operations in the scalar fit's
// order (no FMA, no cross-lane arithmetic), so an AU's numbers are OneRingBasis::transformsInto's, bit for bit,
// whatever AUs share its group.

#include "facsmap/transfer/one_ring_transform.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace facsmap::detail {

// AUs per lane group: four doubles, one AVX2 vector.
constexpr std::size_t kFitLanes = 4;

// The fit's scratch (deformed positions side by side, the per-vertex triangle sums and which vertices to fit), kept
// from call to call so its pages are mapped and in cache once.
struct FitWorkspace {
    std::vector<double> positions;
    std::vector<double> sums;
    std::vector<std::uint8_t> fit;
};

// Delta_i = T_i - I of up to kFitLanes deformed shapes (same topology as the basis's neutral), rounded to float:
// entry c (column-major 3x3) of shape a at vertex i goes to out[i * rowStride + c * componentStride + a].
// @throws InvalidInput when there are more than kFitLanes shapes or one has the wrong size or is non-finite.
void fitDeviations(const OneRingBasis& basis, std::span<const Positions* const> shapes, float* out,
                   std::size_t rowStride, std::size_t componentStride, FitWorkspace& workspace);

} // namespace facsmap::detail
