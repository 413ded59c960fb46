#include "facsmap/core/error.hpp"

namespace facsmap {
namespace {

std::string describe(const std::filesystem::path& file, std::size_t position, IoError::Where where,
                     const std::string& problem) {
    std::string text = file.string();
    if (where == IoError::Where::Line) {
        // Appended piece by piece: GCC 12 reports a false -Wrestrict inside `":" + std::string&&` (its PR 105329).
        text += ':';
        text += std::to_string(position);
    } else if (where == IoError::Where::Byte) {
        text += ": byte ";
        text += std::to_string(position);
    }
    return text + ": " + problem;
}

} // namespace

IoError::IoError(const std::filesystem::path& file, const std::string& problem)
    : Error(describe(file, 0, Where::None, problem)), file_(file) {}

IoError::IoError(const std::filesystem::path& file, std::size_t position, Where where, const std::string& problem)
    : Error(describe(file, position, where, problem)), file_(file), position_(position), where_(where) {}

} // namespace facsmap
