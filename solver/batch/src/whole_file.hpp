#pragma once
// Private helper of the batch module's readers (manifest, done records, shard summaries): a whole small file's text.

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

namespace facsmap::detail {

/// The file's bytes, or nothing when it cannot be opened (each reader says what that means for its file).
inline std::optional<std::string> readWholeFile(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        return std::nullopt;
    }
    std::ostringstream content;
    content << in.rdbuf();
    return content.str();
}

} // namespace facsmap::detail
