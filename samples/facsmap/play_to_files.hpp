#pragma once
// Plays a recipe on a rig with the GPU Player and writes every frame as a mesh of the target (its own faces and
// vertex order). Shared by `facsmap animate` and `facsmap demo`.

#include "facsmap/io/mesh_io.hpp"
#include "facsmap/core/progress.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/rig.hpp"

#include <filesystem>
#include <string>

namespace facsmap::cli {

struct PlayToFilesOptions {
    double fps = 30.0;
    std::string extension = ".obj"; ///< ".obj" or ".ply"
};

struct PlayToFilesResult {
    std::size_t frames = 0;
    double gpuMillisecondsMedian = 0.0; ///< GPU time of one frame (timestamps)
    std::string device;
};

/// Writes DIR/frame_0000.ext ... for t = 0, 1/fps, ... up to the recipe's duration.
/// @throws InvalidInput when the recipe uses an AU the rig lacks, or fps is not positive; VulkanError; IoError.
PlayToFilesResult playToFiles(const Rig& rig, const Recipe& recipe, const std::filesystem::path& dir,
                              const PlayToFilesOptions& options, Progress* progress);

} // namespace facsmap::cli
