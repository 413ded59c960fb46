#include "facsmap/solver/mesh_io.hpp"

#include "facsmap/solver/error.hpp"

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
    if (extension == ".obj")
        return MeshFormat::Obj;
    if (extension == ".ply")
        return MeshFormat::Ply;
    throw IoError(file, "unknown mesh format '" + file.extension().string() + "' (expected .obj or .ply)");
}

bool isMeshFile(const std::filesystem::path& file) noexcept {
    const std::string extension = lowerExtension(file);
    return extension == ".obj" || extension == ".ply";
}

Mesh readMesh(const std::filesystem::path& file) {
    return meshFormatOf(file) == MeshFormat::Obj ? readObj(file) : readPly(file);
}

void writeMesh(const std::filesystem::path& file, const Mesh& mesh) {
    writeMesh(file, mesh, PlyWriteOptions{});
}

void writeMesh(const std::filesystem::path& file, const Mesh& mesh, const PlyWriteOptions& plyOptions) {
    if (meshFormatOf(file) == MeshFormat::Obj) {
        writeObj(file, mesh);
    } else {
        writePly(file, mesh, plyOptions);
    }
}

} // namespace facsmap
