#pragma once
/// @file
/// Locating the real face data (../shared/data and its README). Used by the CLI, the benchmarks and the tests.

#include <filesystem>
#include <optional>
#include <span>

namespace facsmap {

/// FACSMAP_DATA when set (nullopt if it does not name a directory), otherwise the first of
/// `<root>/../shared/data` for each root given, then for the working directory.
std::optional<std::filesystem::path> findSharedData(std::span<const std::filesystem::path> roots = {});

} // namespace facsmap
