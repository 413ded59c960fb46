#pragma once
// Private: a nanoflann k-d tree over the rows of an N x 3 position matrix (the library does the tree; this only
// adapts our storage to its dataset interface).

#include "facsmap/core/mesh.hpp"

#include <nanoflann.hpp>

#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace facsmap::detail {

/// nanoflann's dataset interface over a Positions matrix it does not own.
struct PositionsAdaptor {
    const Positions* positions = nullptr;
    std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(positions->rows()); }
    double kdtree_get_pt(std::size_t i, std::size_t d) const {
        return (*positions)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d));
    }
    template <class Box> bool kdtree_get_bbox(Box&) const { return false; }
};

/// A 3-d k-d tree over rows of `points` (which must outlive it and not move).
class KdTree3 {
  public:
    using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PositionsAdaptor>,
                                                     PositionsAdaptor, 3, std::uint32_t>;
    explicit KdTree3(const Positions& points)
        : adaptor_{&points}, tree_(std::make_unique<Tree>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16))) {
        tree_->buildIndex();
    }
    // The tree holds a reference to adaptor_: the object must stay where it was built.
    KdTree3(const KdTree3&) = delete;
    KdTree3& operator=(const KdTree3&) = delete;
    /// Index and squared distance of the nearest point.
    std::pair<std::uint32_t, double> nearest(const Eigen::Vector3d& q) const {
        std::uint32_t index = 0;
        double d2 = 0.0;
        nanoflann::KNNResultSet<double, std::uint32_t> result(1);
        result.init(&index, &d2);
        tree_->findNeighbors(result, q.data(), nanoflann::SearchParams());
        return {index, d2};
    }
    /// Up to k nearest, nearest first; fills indices and squared distances.
    std::size_t knn(const Eigen::Vector3d& q, std::size_t k, std::uint32_t* indices, double* d2) const {
        return tree_->knnSearch(q.data(), k, indices, d2);
    }
    /// All points within `radius` (not squared), unsorted.
    void radius(const Eigen::Vector3d& q, double radius, std::vector<std::pair<std::uint32_t, double>>& out) const {
        out.clear();
        tree_->radiusSearch(q.data(), radius * radius, out, nanoflann::SearchParams(32, 0.0F, false));
    }

  private:
    PositionsAdaptor adaptor_;
    std::unique_ptr<Tree> tree_;
};

} // namespace facsmap::detail
