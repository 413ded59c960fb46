#include "facsmap/core/mesh.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <cmath>

namespace facsmap {

void Faces::add(std::span<const std::uint32_t> vertices) {
    if (vertices.size() < 3) {
        throw InvalidInput("face " + std::to_string(size()) + " has " + std::to_string(vertices.size()) +
                           " vertices; a face needs at least 3");
    }
    indices_.insert(indices_.end(), vertices.begin(), vertices.end());
    offsets_.push_back(static_cast<std::uint32_t>(indices_.size()));
}

void Faces::reserve(std::size_t faces, std::size_t indices) {
    offsets_.reserve(faces + 1);
    indices_.reserve(indices);
}

std::map<std::size_t, std::size_t> Faces::arityHistogram() const {
    std::map<std::size_t, std::size_t> histogram;
    for (std::size_t f = 0; f < size(); ++f) {
        ++histogram[arity(f)];
    }
    return histogram;
}

std::size_t Faces::vertexBound() const {
    if (indices_.empty()) {
        return 0;
    }
    return static_cast<std::size_t>(*std::max_element(indices_.begin(), indices_.end())) + 1;
}

std::vector<Triangle>
Faces::triangulate(const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>& positions) const {
    std::vector<Triangle> triangles;
    triangles.reserve(indices_.size() - 2 * size());
    for (std::size_t f = 0; f < size(); ++f) {
        const auto v = (*this)[f];
        if (v.size() == 4 && positions.rows() > 0) {
            // The shorter diagonal gives the better-shaped pair of triangles (and matches what
            // most modelling tools do), which matters for closest-point binding near creases.
            const double d02 = (positions.row(v[0]) - positions.row(v[2])).squaredNorm();
            const double d13 = (positions.row(v[1]) - positions.row(v[3])).squaredNorm();
            if (d13 < d02) {
                triangles.push_back({v[0], v[1], v[3]});
                triangles.push_back({v[1], v[2], v[3]});
                continue;
            }
        }
        for (std::size_t k = 1; k + 1 < v.size(); ++k) {
            triangles.push_back({v[0], v[k], v[k + 1]});
        }
    }
    return triangles;
}

void Mesh::validate(const std::string& what) const {
    for (Eigen::Index i = 0; i < positions.rows(); ++i) {
        if (!positions.row(i).allFinite()) {
            throw InvalidInput(what + ": vertex " + std::to_string(i) + " has a non-finite coordinate");
        }
    }
    const std::size_t bound = faces.vertexBound();
    if (bound > vertexCount()) {
        throw InvalidInput(what + ": a face uses vertex " + std::to_string(bound - 1) + " but there are only " +
                           std::to_string(vertexCount()) + " vertices");
    }
    for (std::size_t f = 0; f < faces.size(); ++f) {
        if (const auto v = repeatedCorner(faces[f])) {
            throw InvalidInput(what + ": face " + std::to_string(f) + " uses vertex " + std::to_string(*v) + " twice");
        }
    }
    if (normals.rows() != 0 && normals.rows() != positions.rows()) {
        throw InvalidInput(what + ": " + std::to_string(normals.rows()) + " normals for " +
                           std::to_string(vertexCount()) + " vertices");
    }
    if (texcoords.rows() != 0 && texcoords.rows() != positions.rows()) {
        throw InvalidInput(what + ": " + std::to_string(texcoords.rows()) + " texture coordinates for " +
                           std::to_string(vertexCount()) + " vertices");
    }
}

std::optional<std::uint32_t> repeatedCorner(std::span<const std::uint32_t> face) {
    if (face.size() <= 16) {
        for (std::size_t a = 0; a < face.size(); ++a) {
            for (std::size_t b = a + 1; b < face.size(); ++b) {
                if (face[a] == face[b]) {
                    return face[a];
                }
            }
        }
        return std::nullopt;
    }
    std::vector<std::uint32_t> sorted(face.begin(), face.end());
    std::sort(sorted.begin(), sorted.end());
    const auto twice = std::adjacent_find(sorted.begin(), sorted.end());
    return twice != sorted.end() ? std::optional<std::uint32_t>(*twice) : std::nullopt;
}

Bounds boundsOf(const Positions& positions) {
    if (positions.rows() == 0) {
        throw InvalidInput("bounds of an empty set of positions");
    }
    return {positions.colwise().minCoeff().transpose(), positions.colwise().maxCoeff().transpose()};
}

} // namespace facsmap
