#pragma once
/// @file
/// Reading and writing meshes and point clouds by file extension (.obj, .ply; case-insensitive).
/// Readers keep the vertex order and the faces exactly as given (no triangulation, no welding);
/// writers write through writeFileAtomically, so an output file appears whole or not at all.

#include "facsmap/core/mesh.hpp"
#include "facsmap/io/obj_io.hpp"
#include "facsmap/io/ply_io.hpp"

#include <filesystem>
#include <span>
#include <vector>

namespace facsmap {

/// The mesh formats facsmap reads and writes.
enum class MeshFormat { Obj, Ply };

/// The format named by `file`'s extension (".obj"/".OBJ", ".ply"...).
/// @throws IoError naming the file when the extension is neither .obj nor .ply.
MeshFormat meshFormatOf(const std::filesystem::path& file);

/// True when `file`'s extension names a mesh format facsmap reads (used to pick mesh files out of a directory).
bool isMeshFile(const std::filesystem::path& file) noexcept;

/// Reads an OBJ or PLY file (chosen by extension) into a Mesh; a file with vertices and no faces is a point cloud.
/// The result satisfies Mesh::validate.
/// @throws IoError naming the file (and line or byte offset) for unknown extensions, unreadable or malformed files.
Mesh readMesh(const std::filesystem::path& file);

/// Reads several files as readMesh does, on up to `threads` cores (0: all): the result is in the order given and does
/// not depend on the thread count.
/// @throws IoError of the first file, in the order given, that cannot be read.
std::vector<Mesh> readMeshes(std::span<const std::filesystem::path> files, unsigned threads = 0);

/// Writes `mesh` as OBJ or PLY (chosen by extension); PLY is binary little endian with double coordinates.
/// @throws IoError naming the file when it cannot be written or the extension is unknown;
/// @throws InvalidInput when the mesh fails Mesh::validate.
void writeMesh(const std::filesystem::path& file, const Mesh& mesh);

/// As writeMesh, with the PLY encoding and precision given (ignored for OBJ).
void writeMesh(const std::filesystem::path& file, const Mesh& mesh, const PlyWriteOptions& plyOptions);

} // namespace facsmap
