#pragma once
// Reading a source face from files: the neutral, its AU shapes (a directory of meshes or a list of files; a shape's
// name is its file's stem) and its landmarks. Shared by `facsmap transfer` and `facsmap demo --data`.

#include "facsmap/pipeline/transfer_pipeline.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace facsmap::cli {

/// Every mesh file of a directory (links followed) in name order, or the files given, checked to exist.
/// @throws IoError for a missing path or a directory holding no mesh file; InvalidInput for duplicate shape names.
std::vector<std::filesystem::path> shapeFiles(const std::vector<std::string>& dirOrFiles);

/// Reads the neutral, every shape (each must have the neutral's vertex count) and the landmarks (none when
/// `landmarks` is empty: the caller finds them).
/// @throws IoError naming the file for unreadable or mismatched inputs.
SourceFace readSourceFace(const std::filesystem::path& neutral, const std::vector<std::filesystem::path>& shapes,
                          const std::filesystem::path& landmarks, unsigned threads = 0);

} // namespace facsmap::cli
