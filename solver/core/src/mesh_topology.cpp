#include "facsmap/core/mesh_topology.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <numeric>

namespace facsmap {
namespace {

void checkRange(const Faces& faces, std::size_t vertexCount) {
    if (faces.vertexBound() > vertexCount) {
        throw InvalidInput("faces use vertex " + std::to_string(faces.vertexBound() - 1) + " but there are only " +
                           std::to_string(vertexCount) + " vertices");
    }
}

// Union-find with path halving; union by smaller root so labels stay deterministic.
struct DisjointSets {
    std::vector<std::uint32_t> parent;
    explicit DisjointSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0U); }
    std::uint32_t find(std::uint32_t x) {
        while (parent[x] != x) {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        return x;
    }
    void unite(std::uint32_t a, std::uint32_t b) {
        a = find(a);
        b = find(b);
        if (a != b) {
            parent[std::max(a, b)] = std::min(a, b);
        }
    }
};

std::vector<std::uint64_t> sortedEdgeKeys(const Faces& faces) {
    std::vector<std::uint64_t> keys;
    keys.reserve(faces.indices().size());
    for (std::size_t f = 0; f < faces.size(); ++f) {
        const auto polygon = faces[f];
        for (std::size_t k = 0; k < polygon.size(); ++k) {
            std::uint32_t a = polygon[k];
            std::uint32_t b = polygon[(k + 1) % polygon.size()];
            if (a > b) std::swap(a, b);
            keys.push_back((std::uint64_t{a} << 32U) | b);
        }
    }
    std::sort(keys.begin(), keys.end());
    return keys;
}

} // namespace

std::vector<Edge> edgesOf(const Faces& faces) {
    const std::vector<std::uint64_t> keys = sortedEdgeKeys(faces);
    std::vector<Edge> edges;
    for (std::size_t i = 0; i < keys.size();) {
        std::size_t j = i;
        while (j < keys.size() && keys[j] == keys[i]) ++j;
        edges.push_back({static_cast<std::uint32_t>(keys[i] >> 32U), static_cast<std::uint32_t>(keys[i] & 0xffffffffU),
                         static_cast<std::uint32_t>(j - i)});
        i = j;
    }
    return edges;
}

std::vector<std::array<bool, 3>> triangleBorderEdges(std::span<const Triangle> triangles) {
    std::vector<std::uint64_t> keys;
    keys.reserve(3 * triangles.size());
    auto key = [](std::uint32_t i, std::uint32_t j) {
        return (static_cast<std::uint64_t>(std::min(i, j)) << 32U) | std::max(i, j);
    };
    for (const Triangle& t : triangles) {
        for (int k = 0; k < 3; ++k) keys.push_back(key(t[(k + 1) % 3], t[(k + 2) % 3]));
    }
    std::vector<std::uint64_t> sorted = keys;
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::array<bool, 3>> border(triangles.size());
    for (std::size_t f = 0; f < triangles.size(); ++f) {
        for (std::size_t k = 0; k < 3; ++k) {
            const auto [first, last] = std::equal_range(sorted.begin(), sorted.end(), keys[3 * f + k]);
            border[f][k] = last - first == 1;
        }
    }
    return border;
}

std::vector<bool> boundaryVertices(const Faces& faces, std::size_t vertexCount) {
    checkRange(faces, vertexCount);
    std::vector<bool> boundary(vertexCount, false);
    for (const Edge& edge : edgesOf(faces)) {
        if (edge.faceCount == 1) {
            boundary[edge.a] = true;
            boundary[edge.b] = true;
        }
    }
    return boundary;
}

VertexAdjacency vertexAdjacency(const Faces& faces, std::size_t vertexCount) {
    checkRange(faces, vertexCount);
    const std::vector<Edge> edges = edgesOf(faces);
    VertexAdjacency adjacency;
    adjacency.offsets.assign(vertexCount + 1, 0);
    for (const Edge& edge : edges) {
        ++adjacency.offsets[edge.a + 1];
        ++adjacency.offsets[edge.b + 1];
    }
    std::partial_sum(adjacency.offsets.begin(), adjacency.offsets.end(), adjacency.offsets.begin());
    adjacency.neighbours.resize(adjacency.offsets.back());
    std::vector<std::uint32_t> fill(adjacency.offsets.begin(), adjacency.offsets.end() - 1);
    for (const Edge& edge : edges) {
        adjacency.neighbours[fill[edge.a]++] = edge.b;
        adjacency.neighbours[fill[edge.b]++] = edge.a;
    }
    for (std::size_t v = 0; v < vertexCount; ++v) {
        std::sort(adjacency.neighbours.begin() + adjacency.offsets[v],
                  adjacency.neighbours.begin() + adjacency.offsets[v + 1]);
    }
    return adjacency;
}

Components connectedComponents(const Faces& faces, std::size_t vertexCount) {
    checkRange(faces, vertexCount);
    DisjointSets sets(vertexCount);
    std::vector<bool> used(vertexCount, false);
    for (std::size_t f = 0; f < faces.size(); ++f) {
        const auto polygon = faces[f];
        for (const std::uint32_t v : polygon) {
            used[v] = true;
            sets.unite(polygon[0], v);
        }
    }
    Components components;
    components.label.assign(vertexCount, 0);
    std::vector<std::uint32_t> labelOfRoot(vertexCount, UINT32_MAX);
    for (std::uint32_t v = 0; v < vertexCount; ++v) {
        const std::uint32_t root = sets.find(v);
        if (labelOfRoot[root] == UINT32_MAX) {
            labelOfRoot[root] = static_cast<std::uint32_t>(components.count++);
        }
        components.label[v] = labelOfRoot[root];
        if (!used[v]) ++components.isolated;
    }
    return components;
}

std::string guessUnit(const Bounds& bounds) {
    const Eigen::Vector3d extent = bounds.extent();
    const double largest = extent.maxCoeff();
    const double smallest = extent.minCoeff();
    if (!(largest > 0.0)) {
        return "unknown";
    }
    // A standing body is long and thin; a face or head is about as deep as it is tall.
    const bool elongated = smallest <= 0.0 || largest / smallest > 2.5;
    struct Unit {
        const char* name;
        double cm;
    };
    const Unit units[] = {{"mm", 0.1}, {"cm", 1.0}, {"dm", 10.0}, {"m", 100.0}};
    for (const Unit& unit : units) {
        const double size = largest * unit.cm;
        if (elongated && size >= 100.0 && size <= 230.0) {
            return std::string(unit.name) + " (body-sized)";
        }
    }
    for (const Unit& unit : units) {
        const double size = largest * unit.cm;
        // 10-60 cm spans a face mask up to a bust with neck and shoulders; the span is under a factor of 10,
        // so at most one unit fits.
        if (size >= 10.0 && size <= 60.0) {
            return std::string(unit.name) + " (face/head-sized)";
        }
    }
    for (const Unit& unit : units) {
        const double size = largest * unit.cm;
        if (size >= 100.0 && size <= 230.0) {
            return std::string(unit.name) + " (body-sized)";
        }
    }
    return "unknown";
}

MeshStats analyseMesh(const Mesh& mesh) {
    MeshStats stats;
    stats.vertices = mesh.vertexCount();
    stats.faces = mesh.faces.size();
    stats.facesByArity = mesh.faces.arityHistogram();
    if (stats.vertices > 0) {
        stats.bounds = boundsOf(mesh.positions);
        stats.unitGuess = guessUnit(*stats.bounds);
    } else {
        stats.unitGuess = "unknown";
    }
    checkRange(mesh.faces, stats.vertices);
    const std::vector<Edge> edges = edgesOf(mesh.faces);
    stats.edges = edges.size();
    DisjointSets boundarySets(stats.vertices);
    std::vector<bool> onBoundary(stats.vertices, false);
    for (const Edge& edge : edges) {
        if (edge.faceCount == 1) {
            ++stats.boundaryEdges;
            boundarySets.unite(edge.a, edge.b);
            onBoundary[edge.a] = true;
            onBoundary[edge.b] = true;
        } else if (edge.faceCount > 2) {
            ++stats.nonManifoldEdges;
        }
    }
    for (std::uint32_t v = 0; v < stats.vertices; ++v) {
        if (onBoundary[v] && boundarySets.find(v) == v) ++stats.boundaryLoops;
    }
    const Components components = connectedComponents(mesh.faces, stats.vertices);
    stats.isolatedVertices = components.isolated;
    stats.components = components.count - components.isolated;
    return stats;
}

} // namespace facsmap
