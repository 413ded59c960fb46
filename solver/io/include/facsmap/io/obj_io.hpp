#pragma once
/// @file
/// Wavefront OBJ: "v" positions, optional "vt"/"vn", "f" polygons of any arity kept as given, "p"/"l" and
/// material/group statements ignored. A file with "v" lines and no faces is a point cloud.
///
/// The reader is our own (std::from_chars, correctly rounded) rather than tinyobjloader: tinyobjloader 2.0rc10
/// parses numbers with its own, not correctly rounded routine, which would break the bit-exact round trip of the
/// shortest-digit numbers our writer prints, and it reports no line numbers for the malformed input we must reject
/// (the measurements: docs/METHOD.md, "Reading the inputs").

#include "facsmap/core/mesh.hpp"

#include <filesystem>
#include <string_view>

namespace facsmap {

/// Reads an OBJ file. Missing or unreadable .mtl files are ignored (materials are not used).
/// Per-vertex normals/texture coordinates are kept only when every vertex is given one consistent
/// vn/vt index across all its face corners (vertices no corner gives one take the same-numbered value when
/// the references are the identity and the counts match, as for "f 1//1 2//2 ..."; with no references at all,
/// matching counts keep them by number); otherwise they are dropped, since Mesh stores them per vertex.
/// @throws IoError naming the file and the 1-based line: empty file, no vertices, malformed numbers, NaN/inf
///         coordinates, face indices that are zero, out of range or negative past the start, faces with
///         fewer than 3 vertices.
Mesh readObj(const std::filesystem::path& file);

/// Parses OBJ text already in memory; `file` only names the source in error messages.
/// @throws IoError as readObj.
Mesh parseObj(std::string_view text, const std::filesystem::path& file);

/// Writes `mesh` as OBJ: "v" lines with the shortest digits that read back to the same doubles, "vn" when the
/// mesh has normals, "vt" when it has texture coordinates, then faces (1-based, vertex order kept).
/// @throws InvalidInput when the mesh fails Mesh::validate; @throws IoError when the file cannot be written.
void writeObj(const std::filesystem::path& file, const Mesh& mesh);

} // namespace facsmap
