#include "output_directory.hpp"

#include "facsmap/solver/error.hpp"

namespace facsmap::cli {

void checkOutputDirectory(const std::filesystem::path& directory) {
    namespace fs = std::filesystem;
    const fs::path absolute = fs::absolute(directory);
    // The nearest part of the path that exists must be a directory; what is below it does not exist yet.
    for (fs::path p = absolute; !p.empty(); p = p.parent_path()) {
        std::error_code error;
        const fs::file_status status = fs::status(p, error);
        if (fs::exists(status)) {
            if (!fs::is_directory(status)) {
                throw IoError(p, p == absolute ? "the output directory is a file"
                                               : "is not a directory, so the output directory " +
                                                     directory.string() + " cannot be made in it");
            }
            return;
        }
        if (p == p.parent_path()) {
            return;
        }
    }
}

} // namespace facsmap::cli
