#include "facsmap/geometry/surface_query.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/mesh_topology.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/geometry/detail/kd_tree.hpp"
#include "facsmap/geometry/detail/spatial_order.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace facsmap {

Eigen::Vector3d closestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                       const Eigen::Vector3d& c, Eigen::Vector3d& bary) {
    const Eigen::Vector3d ab = b - a;
    const Eigen::Vector3d ac = c - a;
    const Eigen::Vector3d ap = p - a;
    const double d1 = ab.dot(ap);
    const double d2 = ac.dot(ap);
    if (d1 <= 0.0 && d2 <= 0.0) {
        bary = {1, 0, 0};
        return a;
    }
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp);
    const double d4 = ac.dot(bp);
    if (d3 >= 0.0 && d4 <= d3) {
        bary = {0, 1, 0};
        return b;
    }
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        const double v = d1 / (d1 - d3);
        bary = {1 - v, v, 0};
        return a + v * ab;
    }
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp);
    const double d6 = ac.dot(cp);
    if (d6 >= 0.0 && d5 <= d6) {
        bary = {0, 0, 1};
        return c;
    }
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        const double w = d2 / (d2 - d6);
        bary = {1 - w, 0, w};
        return a + w * ac;
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        bary = {0, 1 - w, w};
        return b + w * (c - b);
    }
    const double sum = va + vb + vc;
    if (!(std::abs(sum) > 0.0)) { // degenerate triangle: fall back to its first vertex
        bary = {1, 0, 0};
        return a;
    }
    const double denom = 1.0 / sum;
    const double v = vb * denom;
    const double w = vc * denom;
    bary = {1 - v - w, v, w};
    return a + ab * v + ac * w;
}

// ---------------------------------------------------------------------------------------------------------------
struct TriangleMeshQuery::Impl {
    Positions positions;
    std::vector<Triangle> triangles;
    Positions normals;
    Positions centroids;
    std::vector<double> radius; // bounding sphere radius about the centroid
    std::vector<bool> boundaryVertex;
    std::vector<std::array<bool, 3>> boundaryEdge; // edge k is opposite vertex k
    // Triangles grouped by bounding radius (each level at most twice the previous): a search pads by its own
    // level's largest radius, so a few big triangles (scan backs, caps) do not widen every small-triangle search.
    struct Level {
        Positions centroids;
        std::vector<std::uint32_t> faces;
        double maxRadius = 0.0;
        std::unique_ptr<detail::KdTree3> tree;
    };
    std::vector<std::unique_ptr<Level>> levels;
};

TriangleMeshQuery::TriangleMeshQuery(Positions positions, std::vector<Triangle> triangles)
    : impl_(std::make_unique<Impl>()) {
    if (triangles.empty()) {
        throw InvalidInput("closest-point query: the mesh has no triangles");
    }
    const auto n = static_cast<std::uint32_t>(positions.rows());
    for (const Triangle& t : triangles) {
        for (std::uint32_t v : t) {
            if (v >= n) {
                throw InvalidInput("closest-point query: triangle vertex " + std::to_string(v) + " out of range (" +
                                   std::to_string(n) + " vertices)");
            }
        }
    }
    if (!positions.allFinite()) {
        throw InvalidInput("closest-point query: a position is not finite");
    }
    Impl& m = *impl_;
    m.positions = std::move(positions);
    m.triangles = std::move(triangles);
    m.normals = facsmap::vertexNormals(m.positions, m.triangles);
    const std::size_t tc = m.triangles.size();
    m.centroids.resize(static_cast<Eigen::Index>(tc), 3);
    m.radius.resize(tc);
    for (std::size_t f = 0; f < tc; ++f) {
        const Triangle& t = m.triangles[f];
        const Eigen::Vector3d a = m.positions.row(t[0]);
        const Eigen::Vector3d b = m.positions.row(t[1]);
        const Eigen::Vector3d c = m.positions.row(t[2]);
        const Eigen::Vector3d g = (a + b + c) / 3.0;
        m.centroids.row(static_cast<Eigen::Index>(f)) = g;
        m.radius[f] = std::max({(a - g).norm(), (b - g).norm(), (c - g).norm()});
    }
    m.boundaryEdge = triangleBorderEdges(m.triangles);
    m.boundaryVertex.assign(n, false);
    for (std::size_t f = 0; f < tc; ++f) {
        for (int k = 0; k < 3; ++k) {
            if (m.boundaryEdge[f][static_cast<std::size_t>(k)]) {
                m.boundaryVertex[m.triangles[f][(k + 1) % 3]] = true;
                m.boundaryVertex[m.triangles[f][(k + 2) % 3]] = true;
            }
        }
    }
    std::vector<double> sorted = m.radius;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(tc / 2), sorted.end());
    const double firstBound = std::max(sorted[tc / 2], 1e-300);
    std::vector<std::vector<std::uint32_t>> byLevel;
    for (std::size_t f = 0; f < tc; ++f) {
        std::size_t level = 0;
        for (double bound = firstBound; m.radius[f] > bound && level < 40; bound *= 2.0) {
            ++level;
        }
        if (byLevel.size() <= level) {
            byLevel.resize(level + 1);
        }
        byLevel[level].push_back(static_cast<std::uint32_t>(f));
    }
    for (std::vector<std::uint32_t>& faces : byLevel) {
        if (faces.empty()) {
            continue;
        }
        auto level = std::make_unique<Impl::Level>();
        level->centroids.resize(static_cast<Eigen::Index>(faces.size()), 3);
        for (std::size_t k = 0; k < faces.size(); ++k) {
            level->centroids.row(static_cast<Eigen::Index>(k)) = m.centroids.row(faces[k]);
            level->maxRadius = std::max(level->maxRadius, m.radius[faces[k]]);
        }
        level->faces = std::move(faces);
        level->tree = std::make_unique<detail::KdTree3>(level->centroids);
        m.levels.push_back(std::move(level));
    }
}

TriangleMeshQuery::~TriangleMeshQuery() = default;

const Positions& TriangleMeshQuery::points() const noexcept { return impl_->positions; }
const std::vector<Triangle>& TriangleMeshQuery::triangles() const noexcept { return impl_->triangles; }
const Positions& TriangleMeshQuery::vertexNormals() const noexcept { return impl_->normals; }
const std::vector<bool>& TriangleMeshQuery::boundaryVertices() const noexcept { return impl_->boundaryVertex; }

SurfaceSample TriangleMeshQuery::closest(const Eigen::Vector3d& q) const {
    return closest(q, std::numeric_limits<std::uint32_t>::max());
}

SurfaceSample TriangleMeshQuery::closest(const Eigen::Vector3d& q, std::uint32_t hint) const {
    const Impl& m = *impl_;
    auto test = [&](std::uint32_t f, SurfaceSample& best) {
        const Triangle& t = m.triangles[f];
        Eigen::Vector3d bary;
        const Eigen::Vector3d p =
            closestPointOnTriangle(q, m.positions.row(t[0]), m.positions.row(t[1]), m.positions.row(t[2]), bary);
        const double d = (p - q).norm();
        if (d < best.distance) {
            best.distance = d;
            best.point = p;
            best.element = f;
            best.barycentric = bary;
        }
    };
    SurfaceSample best;
    best.distance = std::numeric_limits<double>::infinity();
    // The triangles of the nearest centroids bound the answer; any triangle that can beat that bound has its
    // centroid within bound + its own radius <= bound + its level's largest radius.
    if (hint < m.triangles.size()) {
        test(hint, best);
    } else {
        for (const auto& level : m.levels) {
            test(level->faces[level->tree->nearest(q).first], best);
        }
    }
    thread_local std::vector<std::pair<std::uint32_t, double>> candidates;
    for (const auto& level : m.levels) {
        level->tree->radius(q, best.distance + level->maxRadius, candidates);
        for (const auto& [k, cd2] : candidates) {
            const std::uint32_t f = level->faces[k];
            if (std::sqrt(cd2) - m.radius[f] < best.distance) {
                test(f, best);
            }
        }
    }
    const Triangle& t = m.triangles[best.element];
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
        n += best.barycentric[k] * m.normals.row(t[static_cast<std::size_t>(k)]).transpose();
    }
    if (n.squaredNorm() < 1e-24) {
        const Eigen::Vector3d a = m.positions.row(t[0]);
        n = (Eigen::Vector3d(m.positions.row(t[1])) - a).cross(Eigen::Vector3d(m.positions.row(t[2])) - a);
    }
    best.normal = n.normalized();
    best.sampleDistance = best.distance;
    // On the boundary when the point lies on a boundary edge (its opposite weight is ~0) or is a boundary vertex.
    constexpr double eps = 1e-9;
    for (int k = 0; k < 3; ++k) {
        const auto uk = static_cast<std::size_t>(k);
        if (best.barycentric[k] < eps && m.boundaryEdge[best.element][uk]) {
            best.onBoundary = true;
        }
        if (best.barycentric[k] > 1.0 - eps && m.boundaryVertex[t[uk]]) {
            best.onBoundary = true;
        }
    }
    return best;
}

// ---------------------------------------------------------------------------------------------------------------
struct PointCloudQuery::Impl {
    Positions points;
    Positions normals;
    std::vector<bool> boundary;
    // The tree is built over a copy in spatial order (its build and its queries then walk memory in order:
    // 2x faster to build on a 1M-point cloud sampled in random order); order maps back to `points`.
    std::vector<std::uint32_t> order;
    Positions sorted;
    std::unique_ptr<detail::KdTree3> tree;
};

PointCloudQuery::PointCloudQuery(Positions points, Positions normals, std::vector<bool> boundary)
    : impl_(std::make_unique<Impl>()) {
    if (points.rows() == 0) {
        throw InvalidInput("closest-point query: the point cloud is empty");
    }
    if (normals.rows() != points.rows()) {
        throw InvalidInput("closest-point query: " + std::to_string(normals.rows()) + " normals for " +
                           std::to_string(points.rows()) + " points");
    }
    if (!boundary.empty() && boundary.size() != static_cast<std::size_t>(points.rows())) {
        throw InvalidInput("closest-point query: boundary flags do not match the points");
    }
    if (!points.allFinite() || !normals.allFinite()) {
        throw InvalidInput("closest-point query: a point or normal is not finite");
    }
    impl_->points = std::move(points);
    impl_->normals = std::move(normals);
    impl_->boundary = std::move(boundary);
    impl_->order = detail::spatialOrder(impl_->points);
    impl_->sorted = detail::reordered(impl_->points, impl_->order);
    impl_->tree = std::make_unique<detail::KdTree3>(impl_->sorted);
}

PointCloudQuery::~PointCloudQuery() = default;

const Positions& PointCloudQuery::points() const noexcept { return impl_->points; }
const Positions& PointCloudQuery::normals() const noexcept { return impl_->normals; }

SurfaceSample PointCloudQuery::closest(const Eigen::Vector3d& q) const {
    const Impl& m = *impl_;
    const auto [k, d2] = m.tree->nearest(q);
    const std::uint32_t i = m.order[k];
    SurfaceSample s;
    s.element = i;
    const Eigen::Vector3d p = m.points.row(i);
    s.normal = m.normals.row(i);
    s.point = q - s.normal * s.normal.dot(q - p);
    s.distance = (q - s.point).norm();
    s.sampleDistance = std::sqrt(d2);
    s.onBoundary = !m.boundary.empty() && m.boundary[i];
    return s;
}

double PointCloudQuery::distanceTo(const Eigen::Vector3d& q) const { return std::sqrt(impl_->tree->nearest(q).second); }

std::vector<std::uint32_t> PointCloudQuery::nearest(const Eigen::Vector3d& q, std::size_t k) const {
    k = std::min<std::size_t>(k, static_cast<std::size_t>(impl_->points.rows()));
    std::vector<std::uint32_t> idx(k);
    std::vector<double> d2(k);
    idx.resize(impl_->tree->knn(q, k, idx.data(), d2.data()));
    for (std::uint32_t& i : idx) {
        i = impl_->order[i];
    }
    return idx;
}

} // namespace facsmap
