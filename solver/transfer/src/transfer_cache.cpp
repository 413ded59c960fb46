#include "facsmap/transfer/transfer_cache.hpp"

#include <algorithm>

namespace facsmap {
namespace {

// Exact equality (a NaN never equals, so a non-finite input is never shared and fails where it is built).
bool samePositions(const Positions& a, const Positions& b) {
    return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

bool sameTriangles(std::span<const Triangle> a, std::span<const Triangle> b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end());
}

} // namespace

TransferCache::Counts TransferCache::counts() const noexcept {
    return Counts{factors_.built(), factors_.shared(), sourcesBuilt_, sourcesShared_};
}

TransferCache::PreparedSource TransferCache::source(const Positions& neutral, std::span<const Triangle> triangles,
                                                    std::span<const Positions> shapes,
                                                    const DeviationTransferOptions& options) {
    if (source_ && source_->smoothing == options.transformSmoothing &&
        source_->oneRing.flatTolerance == options.oneRing.flatTolerance &&
        source_->oneRing.regularisation == options.oneRing.regularisation && samePositions(source_->neutral, neutral) &&
        sameTriangles(source_->triangles, triangles) &&
        std::equal(source_->shapes.begin(), source_->shapes.end(), shapes.begin(), shapes.end(), samePositions)) {
        ++sourcesShared_;
        return source_->prepared;
    }
    auto built = std::make_unique<Source>();
    built->neutral = neutral;
    built->triangles.assign(triangles.begin(), triangles.end());
    built->shapes.assign(shapes.begin(), shapes.end());
    built->oneRing = options.oneRing;
    built->smoothing = options.transformSmoothing;
    auto prepared = std::make_shared<const TransferSource>(neutral, triangles, options.oneRing);
    built->prepared.transforms =
        std::make_shared<const SourceTransforms>(*prepared, shapes, options.transformSmoothing, options.threads);
    built->prepared.source = std::move(prepared);
    source_ = std::move(built);
    ++sourcesBuilt_;
    return source_->prepared;
}

} // namespace facsmap
