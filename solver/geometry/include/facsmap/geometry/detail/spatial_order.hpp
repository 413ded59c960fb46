#pragma once
// Private: a spatially coherent order of points (Morton / Z-order of a 2^21 grid over their bounds). Queries of a
// k-d tree made in this order, and a tree built over points stored in it, touch memory that the previous query
// touched: on a 1M-point cloud sampled in random order that made the knn passes of the normals 3-4x faster.
// Ties (equal codes) keep index order, so the order is deterministic.

#include "facsmap/core/mesh.hpp"

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>

namespace facsmap::detail {

inline std::uint64_t spreadBits21(std::uint64_t x) {
    x &= 0x1FFFFFULL;
    x = (x | x << 32) & 0x1F00000000FFFFULL;
    x = (x | x << 16) & 0x1F0000FF0000FFULL;
    x = (x | x << 8) & 0x100F00F00F00F00FULL;
    x = (x | x << 4) & 0x10C30C30C30C30C3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
}

/// Row indices of `points` in Z-order.
inline std::vector<std::uint32_t> spatialOrder(const Positions& points) {
    const auto n = static_cast<std::size_t>(points.rows());
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0U);
    if (n < 2) {
        return order;
    }
    const Eigen::RowVector3d lo = points.colwise().minCoeff();
    const Eigen::RowVector3d extent = points.colwise().maxCoeff() - lo;
    const double size = std::max({extent[0], extent[1], extent[2], 1e-300});
    const double cells = static_cast<double>((1U << 21) - 1);
    std::vector<std::uint64_t> code(n);
    for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t c = 0;
        for (int d = 0; d < 3; ++d) {
            const double t = std::clamp((points(static_cast<Eigen::Index>(i), d) - lo[d]) / size, 0.0, 1.0);
            c |= spreadBits21(static_cast<std::uint64_t>(t * cells)) << d;
        }
        code[i] = c;
    }
    std::sort(order.begin(), order.end(),
              [&](std::uint32_t a, std::uint32_t b) { return code[a] != code[b] ? code[a] < code[b] : a < b; });
    return order;
}

/// The rows of `points` in `order`.
inline Positions reordered(const Positions& points, const std::vector<std::uint32_t>& order) {
    Positions out(static_cast<Eigen::Index>(order.size()), 3);
    for (std::size_t k = 0; k < order.size(); ++k) {
        out.row(static_cast<Eigen::Index>(k)) = points.row(order[k]);
    }
    return out;
}

} // namespace facsmap::detail
