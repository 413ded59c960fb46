#include "facsmap/io/mesh_io.hpp"

#include "facsmap/core/error.hpp"

#include "facsmap/core/detail/parallel_for.hpp"

#include <algorithm>
#include <cctype>

namespace facsmap {
namespace {

std::string lowerExtension(const std::filesystem::path& file) {
    std::string extension = file.extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return extension;
}

} // namespace

MeshFormat meshFormatOf(const std::filesystem::path& file) {
    const std::string extension = lowerExtension(file);
    if (extension == ".obj") return MeshFormat::Obj;
    if (extension == ".ply") return MeshFormat::Ply;
    throw IoError(file, "unknown mesh format '" + file.extension().string() + "' (expected .obj or .ply)");
}

bool isMeshFile(const std::filesystem::path& file) noexcept {
    const std::string extension = lowerExtension(file);
    return extension == ".obj" || extension == ".ply";
}

Mesh readMesh(const std::filesystem::path& file) {
    return meshFormatOf(file) == MeshFormat::Obj ? readObj(file) : readPly(file);
}

std::vector<Mesh> readMeshes(std::span<const std::filesystem::path> files, unsigned threads) {
    std::vector<Mesh> meshes(files.size());
    // Contiguous ranges, each stopping at its first failure: the first failing range's error, rethrown, is the
    // first failing file in the given order.
    detail::parallelFor(
        files.size(),
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) {
                meshes[k] = readMesh(files[k]);
            }
        },
        1, threads);
    return meshes;
}

void writeMesh(const std::filesystem::path& file, const Mesh& mesh) { writeMesh(file, mesh, PlyWriteOptions{}); }

void writeMesh(const std::filesystem::path& file, const Mesh& mesh, const PlyWriteOptions& plyOptions) {
    if (meshFormatOf(file) == MeshFormat::Obj) {
        writeObj(file, mesh);
    } else {
        writePly(file, mesh, plyOptions);
    }
}

} // namespace facsmap
