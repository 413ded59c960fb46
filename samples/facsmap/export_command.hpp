#pragma once
// `facsmap export` as a function, so `facsmap batch` exports in the same process.

#include "facsmap/export/gltf_export.hpp"

#include <string>

namespace facsmap::cli {

struct ExportArgs {
    std::string rig;
    std::string out;
    std::string recipe;
    double fps = 30.0;
    std::string units;
    double epsilon = GltfExportOptions{}.positionEpsilon;
    /// "aus": a morph target per AU; "shapes": one per source shape, under the source's names.
    std::string morphs = "aus";
};

/// Writes args.rig as binary glTF to args.out (atomically) and prints what it wrote.
void runExport(const ExportArgs& args);

} // namespace facsmap::cli
