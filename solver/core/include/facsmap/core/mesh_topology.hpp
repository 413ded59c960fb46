#pragma once
/// @file
/// Edge topology of polygon meshes (boundary, non-manifold edges, adjacency, components) and the summary
/// `facsmap info` prints. Works on Faces alone, so AU frames sharing one topology share these results.

#include "facsmap/core/mesh.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

/// An undirected edge (a < b) and how many face sides use it: 1 boundary, 2 manifold interior, >2 non-manifold.
struct Edge {
    std::uint32_t a = 0;
    std::uint32_t b = 0;
    std::uint32_t faceCount = 0;
};

/// Every distinct edge of `faces`, sorted by (a, b).
std::vector<Edge> edgesOf(const Faces& faces);

/// Per vertex: true when it lies on a boundary edge (an edge used by exactly one face).
/// @throws InvalidInput when a face uses a vertex >= vertexCount.
std::vector<bool> boundaryVertices(const Faces& faces, std::size_t vertexCount);

/// For each triangle, which of its edges lie on the border of the triangle set: used by exactly one triangle (edge
/// k is the one opposite corner k, from corner k+1 to k+2). A quad's diagonal is used twice and so is interior.
std::vector<std::array<bool, 3>> triangleBorderEdges(std::span<const Triangle> triangles);

/// Vertex-to-vertex adjacency over face edges in compressed form: the neighbours of v are
/// neighbours[offsets[v] .. offsets[v+1]), sorted ascending, without duplicates.
struct VertexAdjacency {
    std::vector<std::uint32_t> offsets;
    std::vector<std::uint32_t> neighbours;
    std::span<const std::uint32_t> of(std::size_t v) const {
        return {neighbours.data() + offsets[v], offsets[v + 1] - offsets[v]};
    }
};
/// @throws InvalidInput when a face uses a vertex >= vertexCount.
VertexAdjacency vertexAdjacency(const Faces& faces, std::size_t vertexCount);

/// Connected components over shared vertices. label[v] numbers components 0.. in order of their smallest vertex;
/// a vertex in no face is a component of its own (counted in `isolated` too).
struct Components {
    std::vector<std::uint32_t> label;
    std::size_t count = 0;    ///< all components, isolated vertices included
    std::size_t isolated = 0; ///< vertices used by no face
};
/// @throws InvalidInput when a face uses a vertex >= vertexCount.
Components connectedComponents(const Faces& faces, std::size_t vertexCount);

/// What `facsmap info` reports about one mesh.
struct MeshStats {
    std::size_t vertices = 0;
    std::size_t faces = 0;
    std::map<std::size_t, std::size_t> facesByArity; ///< 3 -> triangles, 4 -> quads, ...
    std::optional<Bounds> bounds;                    ///< absent for a mesh with no vertices
    std::string unitGuess;                           ///< e.g. "cm (face/head-sized)", "dm (body-sized)", "unknown"
    std::size_t edges = 0;
    std::size_t boundaryEdges = 0;
    std::size_t boundaryLoops = 0;    ///< connected chains of boundary edges (loops touching at a vertex count once)
    std::size_t nonManifoldEdges = 0; ///< edges used by more than two faces
    std::size_t components = 0;       ///< connected components of faces (isolated vertices not counted)
    std::size_t isolatedVertices = 0; ///< vertices used by no face (all of them for a point cloud)
};

/// Topology and size summary of `mesh`. @throws InvalidInput when a face index is out of range.
MeshStats analyseMesh(const Mesh& mesh);

/// A guess of the length unit from the bounding box, assuming the object is a human face, head or body:
/// a face, head or bust is 10-60 cm along its largest side, a standing body 100-230 cm and elongated
/// (largest side over 2.5 times the smallest). Returns e.g. "cm (face/head-sized)", "dm (body-sized)",
/// or "unknown" when nothing fits.
std::string guessUnit(const Bounds& bounds);

} // namespace facsmap
