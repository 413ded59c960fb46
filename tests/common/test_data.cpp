#include "test_data.hpp"

#include "facsmap/fixtures/data_dir.hpp"

#include <atomic>
#include <random>
#include <system_error>

namespace facsmap::test {

std::optional<std::filesystem::path> sharedDataDir() {
    const std::filesystem::path roots[] = {FACSMAP_SOURCE_DIR};
    return findSharedData(roots);
}

ScratchDir::ScratchDir(const std::string& tag) {
    static std::atomic<unsigned> counter{0};
    std::random_device entropy;
    path_ = std::filesystem::temp_directory_path() /
            ("facsmap-" + tag + "-" + std::to_string(entropy()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(path_);
}

ScratchDir::~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
}

} // namespace facsmap::test
