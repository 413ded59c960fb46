#pragma once
/// @file
/// Stanford PLY: ASCII, binary_little_endian and binary_big_endian. The reader takes "element vertex" with x, y, z
/// of any scalar type (optional nx, ny, nz; other properties, list or scalar, skipped), "element face" with a
/// "vertex_indices" or "vertex_index" list of any count/index types, and skips every other element.
/// A file without a face element (or with 0 faces) is a point cloud.
/// The writer stores coordinates as double by default, so OBJ -> PLY -> OBJ keeps positions bit-exact.

#include "facsmap/core/mesh.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace facsmap {

struct PlyWriteOptions {
    enum class Encoding { Ascii, BinaryLittleEndian, BinaryBigEndian };
    Encoding encoding = Encoding::BinaryLittleEndian;
    /// double coordinates keep every bit; float halves the file for display-only output.
    bool doublePrecision = true;
    /// Optional per-vertex colour (red, green, blue as uchar properties): empty, or one per vertex.
    std::vector<std::array<std::uint8_t, 3>> colours;
    /// Optional per-vertex scalar written as a float property named `scalarName` (MeshLab reads "quality"): empty,
    /// or one per vertex.
    std::vector<float> scalars;
    std::string scalarName = "quality";
    /// A comment line for the header (e.g. what the colours mean); "written by facsmap" when empty.
    std::string comment;
};

/// Reads a PLY file.
/// @throws IoError naming the file and the header line (header problems, ASCII data problems) or the byte
///         offset (truncated binary data): missing vertex element or x/y/z, unknown format or type,
///         truncated data, NaN/inf coordinates, face indices out of range or negative, faces with < 3 vertices.
Mesh readPly(const std::filesystem::path& file);

/// Writes `mesh` as PLY ("vertex": x y z [nx ny nz] [u v] [red green blue] [scalar]; "face": list uchar|uint
/// vertex_indices).
/// @throws InvalidInput when the mesh fails Mesh::validate or colours / scalars are neither empty nor one per
///         vertex; @throws IoError when the file cannot be written.
void writePly(const std::filesystem::path& file, const Mesh& mesh, const PlyWriteOptions& options = {});

} // namespace facsmap
