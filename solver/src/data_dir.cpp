#include "facsmap/solver/data_dir.hpp"

#include <cstdlib>
#include <vector>

namespace facsmap {

std::optional<std::filesystem::path> findSharedData(std::span<const std::filesystem::path> roots) {
    namespace fs = std::filesystem;
    if (const char* env = std::getenv("FACSMAP_DATA"); env != nullptr && *env != '\0') {
        // An explicit setting that is wrong must not silently fall back to another directory.
        if (fs::is_directory(env)) {
            return fs::path(env);
        }
        return std::nullopt;
    }
    std::vector<fs::path> candidates(roots.begin(), roots.end());
    candidates.push_back(fs::current_path());
    for (const fs::path& root : candidates) {
        const fs::path candidate = root / ".." / "shared" / "data";
        if (fs::is_directory(candidate)) {
            return fs::weakly_canonical(candidate);
        }
    }
    return std::nullopt;
}

} // namespace facsmap
