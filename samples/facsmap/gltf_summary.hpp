#pragma once
// One-line summary of a glTF export, shared by `facsmap export` and `facsmap animate --format glb`.

#include "facsmap/export/gltf_export.hpp"

#include <filesystem>
#include <string>

namespace facsmap::cli {

/// "wrote FILE: vertices, triangles, morph targets (sparse), frames; units -> m; bytes".
std::string describeGltfExport(const std::filesystem::path& file, const std::string& sourceUnits,
                               const GltfExportStats& stats);

} // namespace facsmap::cli
