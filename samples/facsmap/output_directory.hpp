#pragma once
// The commands' --out directories.

#include <filesystem>

namespace facsmap::cli {

/// Refuses, before any work, an output directory that cannot be made: the path or one of its ancestors exists and
/// is not a directory. (A long transfer used to run to its end and then fail creating the directory.)
/// @throws IoError naming the path that is in the way.
void checkOutputDirectory(const std::filesystem::path& directory);

} // namespace facsmap::cli
