#include "nicp_correspondence.hpp"

#include "facsmap/core/detail/parallel_for.hpp"
#include "facsmap/geometry/point_normals.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

namespace facsmap {

ClosestPointPairs::ClosestPointPairs(const SurfaceQuery& target, std::span<const Triangle> triangles,
                                     const NormalisedFrame& frame, const std::vector<bool>& boundary,
                                     std::vector<bool> nearHole, const PairRules& rules)
    : target_(target), triangles_(triangles), frame_(frame), rules_(rules), noData_(boundary),
      nearHole_(std::move(nearHole)) {
    const std::size_t n = boundary.size();
    std::vector<bool> inTriangle(n, false);
    for (const Triangle& t : triangles) {
        for (const std::uint32_t i : t) {
            inTriangle[i] = true;
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        noData_[i] = boundary[i] || !inTriangle[i];
    }
    pairs_.goal.resize(static_cast<Eigen::Index>(n), 3);
    pairs_.weight.assign(n, 0.0);
    distance_.assign(n, 0.0);
    candidate_.assign(n, 0);
    element_.assign(n, std::numeric_limits<std::uint32_t>::max());
}

ClosestPointPairs::Figures ClosestPointPairs::update(const Positions& current, const std::vector<bool>* only) {
    const std::size_t n = noData_.size();
    const Positions normals = vertexNormals(current, triangles_);
    detail::parallelFor(
        n,
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) {
                const auto ii = static_cast<Eigen::Index>(i);
                if (only != nullptr && !(*only)[i]) {
                    continue;
                }
                candidate_[i] = 0;
                if (noData_[i]) {
                    continue;
                }
                const Eigen::Vector3d world = current.row(ii).transpose() * frame_.scale + frame_.centre.transpose();
                const SurfaceSample s = target_.closest(world, element_[i]);
                element_[i] = s.element;
                pairs_.goal.row(ii) = (s.point.transpose() - frame_.centre) / frame_.scale;
                distance_[i] = s.sampleDistance / frame_.scale;
                const double cosine = normals.row(ii).dot(s.normal.transpose());
                const double agreement = rules_.unsignedTargetNormals ? std::abs(cosine) : cosine;
                const double least = nearHole_[i] ? rules_.cosHoleNormalAngle : rules_.cosMaxNormalAngle;
                candidate_[i] = (!s.onBoundary && agreement >= least) ? 1 : 0;
            }
        },
        2048, rules_.threads);
    std::vector<double> accepted;
    accepted.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (candidate_[i] != 0 && distance_[i] <= rules_.maxDistance) {
            accepted.push_back(distance_[i]);
        }
    }
    double limit = rules_.maxDistance;
    if (!accepted.empty()) {
        std::nth_element(accepted.begin(), accepted.begin() + static_cast<std::ptrdiff_t>(accepted.size() / 2),
                         accepted.end());
        limit =
            std::min(limit, std::max(rules_.minRejectDistance, rules_.rejectFactor * accepted[accepted.size() / 2]));
    }
    Figures figures;
    for (std::size_t i = 0; i < n; ++i) {
        const bool ok = candidate_[i] != 0 && distance_[i] <= limit;
        pairs_.weight[i] = ok ? 1.0 : 0.0;
        if (ok) {
            ++figures.accepted;
            const auto ii = static_cast<Eigen::Index>(i);
            figures.squaredDistances += (current.row(ii) - pairs_.goal.row(ii)).squaredNorm();
        }
    }
    return figures;
}

} // namespace facsmap
