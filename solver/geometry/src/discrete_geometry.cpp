#include "facsmap/geometry/discrete_geometry.hpp"

#include "facsmap/core/error.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace facsmap {
namespace {

void checkTriangles(std::size_t vertexCount, std::span<const Triangle> triangles) {
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        const Triangle& tri = triangles[t];
        for (std::uint32_t v : tri) {
            if (v >= vertexCount) {
                throw InvalidInput("triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) +
                                   " but there are only " + std::to_string(vertexCount) + " vertices");
            }
        }
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
            throw InvalidInput("triangle " + std::to_string(t) + " repeats a vertex");
        }
    }
}

void checkFinite(const Positions& positions) {
    if (!positions.allFinite()) {
        throw InvalidInput("positions contain a non-finite coordinate");
    }
}

double clampedCotangent(const Eigen::Vector3d& u, const Eigen::Vector3d& v, double maxCotangent) {
    // cot of the angle between u and v = cos / sin = (u.v) / |u x v|; a degenerate corner gives +-max.
    const double sine = u.cross(v).norm();
    const double cosine = u.dot(v);
    if (sine <= 1e-300) {
        return cosine >= 0.0 ? maxCotangent : -maxCotangent;
    }
    return std::clamp(cosine / sine, -maxCotangent, maxCotangent);
}

} // namespace

OneRings::OneRings(std::size_t vertexCount, std::span<const Triangle> triangles) {
    checkTriangles(vertexCount, triangles);
    // Incident triangles per vertex, by counting sort: deterministic and linear.
    std::vector<std::uint32_t> start(vertexCount + 1, 0);
    for (const Triangle& tri : triangles) {
        for (std::uint32_t v : tri) {
            ++start[v + 1];
        }
    }
    for (std::size_t v = 0; v < vertexCount; ++v) {
        start[v + 1] += start[v];
    }
    std::vector<std::uint32_t> incident(start.back());
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        for (std::uint32_t v : triangles[t]) {
            incident[fill[v]++] = static_cast<std::uint32_t>(t);
        }
    }

    boundary_.assign(vertexCount, 0);
    offsets_.reserve(vertexCount + 1);
    neighbours_.reserve(incident.size() + vertexCount);
    std::vector<std::pair<std::uint32_t, std::uint32_t>> wedges; // (next, previous) around the vertex
    std::vector<std::uint8_t> used;
    std::vector<std::uint32_t> ring;
    for (std::size_t v = 0; v < vertexCount; ++v) {
        wedges.clear();
        for (std::uint32_t k = start[v]; k < start[v + 1]; ++k) {
            const Triangle& tri = triangles[incident[k]];
            const int corner = tri[0] == v ? 0 : (tri[1] == v ? 1 : 2);
            wedges.emplace_back(tri[(corner + 1) % 3], tri[(corner + 2) % 3]);
        }
        used.assign(wedges.size(), 0);
        ring.clear();
        // An open fan starts at a wedge whose first vertex ends no other wedge.
        std::size_t first = 0;
        bool open = false;
        for (std::size_t a = 0; a < wedges.size() && !open; ++a) {
            const bool hasPredecessor =
                std::any_of(wedges.begin(), wedges.end(), [&](const auto& w) { return w.second == wedges[a].first; });
            if (!hasPredecessor) {
                first = a;
                open = true;
            }
        }
        if (!wedges.empty()) {
            std::size_t current = first;
            ring.push_back(wedges[current].first);
            while (true) {
                used[current] = 1;
                const std::uint32_t next = wedges[current].second;
                if (next == ring.front()) {
                    break; // closed fan
                }
                ring.push_back(next);
                const auto it = std::find_if(wedges.begin(), wedges.end(), [&](const auto& w) {
                    return w.first == next && used[static_cast<std::size_t>(&w - wedges.data())] == 0;
                });
                if (it == wedges.end()) {
                    break;
                }
                current = static_cast<std::size_t>(it - wedges.begin());
            }
        }
        bool nonManifold = false;
        for (std::size_t a = 0; a < wedges.size(); ++a) {
            if (used[a] != 0) {
                continue;
            }
            nonManifold = true;
            for (std::uint32_t n : {wedges[a].first, wedges[a].second}) {
                if (std::find(ring.begin(), ring.end(), n) == ring.end()) {
                    ring.push_back(n);
                }
            }
        }
        boundary_[v] = (open || nonManifold || wedges.empty()) ? 1 : 0;
        neighbours_.insert(neighbours_.end(), ring.begin(), ring.end());
        offsets_.push_back(static_cast<std::uint32_t>(neighbours_.size()));
    }
}

Eigen::SparseMatrix<double> cotangentLaplacian(const Positions& positions, std::span<const Triangle> triangles,
                                               const CotangentOptions& options) {
    checkFinite(positions);
    const auto n = static_cast<std::size_t>(positions.rows());
    checkTriangles(n, triangles);
    // Off-diagonal weights first, summed per edge, so that clamping acts on the edge weight (cot a + cot b)/2.
    std::vector<Eigen::Triplet<double>> off;
    off.reserve(triangles.size() * 6);
    for (const Triangle& tri : triangles) {
        for (int corner = 0; corner < 3; ++corner) {
            const std::uint32_t o = tri[corner];
            const std::uint32_t a = tri[(corner + 1) % 3];
            const std::uint32_t b = tri[(corner + 2) % 3];
            const Eigen::Vector3d u = positions.row(a) - positions.row(o);
            const Eigen::Vector3d v = positions.row(b) - positions.row(o);
            const double half = 0.5 * clampedCotangent(u, v, options.maxCotangent);
            off.emplace_back(a, b, half);
            off.emplace_back(b, a, half);
        }
    }
    Eigen::SparseMatrix<double> weights(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
    weights.setFromTriplets(off.begin(), off.end());
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(static_cast<std::size_t>(weights.nonZeros()) + n);
    Eigen::VectorXd diagonal = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
    for (Eigen::Index col = 0; col < weights.outerSize(); ++col) {
        for (Eigen::SparseMatrix<double>::InnerIterator it(weights, col); it; ++it) {
            double w = it.value();
            if (options.clampNegativeWeights) {
                w = std::max(w, options.minWeight);
            }
            entries.emplace_back(it.row(), it.col(), -w);
            diagonal[it.row()] += w;
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
        entries.emplace_back(i, i, diagonal[static_cast<Eigen::Index>(i)]);
    }
    Eigen::SparseMatrix<double> laplacian(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
    laplacian.setFromTriplets(entries.begin(), entries.end());
    return laplacian;
}

Eigen::VectorXd mixedVoronoiAreas(const Positions& positions, std::span<const Triangle> triangles) {
    checkFinite(positions);
    checkTriangles(static_cast<std::size_t>(positions.rows()), triangles);
    Eigen::VectorXd areas = Eigen::VectorXd::Zero(positions.rows());
    for (const Triangle& tri : triangles) {
        const Eigen::Vector3d p[3] = {positions.row(tri[0]), positions.row(tri[1]), positions.row(tri[2])};
        const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
        const double scale =
            std::max({(p[1] - p[0]).squaredNorm(), (p[2] - p[1]).squaredNorm(), (p[0] - p[2]).squaredNorm()});
        if (area <= 1e-12 * scale) {
            for (std::uint32_t v : tri) {
                areas[v] += area / 3.0;
            }
            continue;
        }
        int obtuse = -1;
        for (int c = 0; c < 3; ++c) {
            if ((p[(c + 1) % 3] - p[c]).dot(p[(c + 2) % 3] - p[c]) < 0.0) {
                obtuse = c;
            }
        }
        for (int c = 0; c < 3; ++c) {
            if (obtuse == -1) {
                // Voronoi region: 1/8 (|PR|^2 cot Q + |PQ|^2 cot R).
                const Eigen::Vector3d& P = p[c];
                const Eigen::Vector3d& Q = p[(c + 1) % 3];
                const Eigen::Vector3d& R = p[(c + 2) % 3];
                const double cotQ = (P - Q).dot(R - Q) / (P - Q).cross(R - Q).norm();
                const double cotR = (P - R).dot(Q - R) / (P - R).cross(Q - R).norm();
                areas[tri[c]] += 0.125 * ((R - P).squaredNorm() * cotQ + (Q - P).squaredNorm() * cotR);
            } else {
                areas[tri[c]] += c == obtuse ? area / 2.0 : area / 4.0;
            }
        }
    }
    return areas;
}

Positions meanCurvatureNormals(const Positions& positions, std::span<const Triangle> triangles,
                               const CotangentOptions& options) {
    // Accumulated per triangle rather than through the sparse Laplacian: this runs once per AU frame.
    const Eigen::VectorXd areas = mixedVoronoiAreas(positions, triangles);
    Positions normals = Positions::Zero(positions.rows(), 3);
    for (const Triangle& tri : triangles) {
        for (int corner = 0; corner < 3; ++corner) {
            const std::uint32_t o = tri[corner];
            const std::uint32_t a = tri[(corner + 1) % 3];
            const std::uint32_t b = tri[(corner + 2) % 3];
            const Eigen::Vector3d u = positions.row(a) - positions.row(o);
            const Eigen::Vector3d v = positions.row(b) - positions.row(o);
            const double w = 0.5 * clampedCotangent(u, v, options.maxCotangent);
            const Eigen::RowVector3d edge = positions.row(a) - positions.row(b);
            normals.row(a) += w * edge;
            normals.row(b) -= w * edge;
        }
    }
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        normals.row(i) =
            areas[i] > 0.0 ? Eigen::RowVector3d(normals.row(i) / (2.0 * areas[i])) : Eigen::RowVector3d::Zero();
    }
    return normals;
}

Eigen::VectorXd meanRingEdgeLengths(const Positions& positions, const OneRings& rings) {
    Eigen::VectorXd lengths = Eigen::VectorXd::Zero(positions.rows());
    for (std::size_t i = 0; i < rings.vertexCount(); ++i) {
        const auto ring = rings.neighbours(i);
        double sum = 0.0;
        for (std::uint32_t j : ring) {
            sum += (positions.row(static_cast<Eigen::Index>(i)) - positions.row(j)).norm();
        }
        lengths[static_cast<Eigen::Index>(i)] = ring.empty() ? 0.0 : sum / static_cast<double>(ring.size());
    }
    return lengths;
}

} // namespace facsmap
