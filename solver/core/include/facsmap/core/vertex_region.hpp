#pragma once
/// @file
/// Vertex regions: "0-11247" or "0-9408,11248-13293" (comma-separated inclusive ranges of original vertex
/// indices), and cutting a mesh down to one.

#include "facsmap/core/mesh.hpp"

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace facsmap {

/// Parses RANGES into sorted unique vertex indices, each checked against `vertexCount`.
/// @throws InvalidInput naming the text for a malformed range, a reversed range, or an index >= vertexCount.
std::vector<std::uint32_t> parseVertexRanges(std::string_view text, std::size_t vertexCount);

/// A mesh cut to a vertex subset, with the maps between its indices and the original ones.
struct SubMesh {
    Mesh mesh;                              ///< vertices in original order; only faces whose vertices all lie inside
    std::vector<std::uint32_t> toOriginal;  ///< sub index -> original index
    std::vector<std::int64_t> fromOriginal; ///< original index -> sub index, -1 outside
};

/// Cuts `mesh` to `vertices` (sorted unique, in range). Normals and texture coordinates follow their vertices.
/// @throws InvalidInput when an index is out of range or the list is not sorted and unique.
SubMesh cutToVertices(const Mesh& mesh, std::span<const std::uint32_t> vertices);

} // namespace facsmap
