#pragma once
// Where the tests find the real faces of ../shared/data, and scratch directories to write into
// (nothing is ever written into the data directory: CI mounts it read-only).

#include <filesystem>
#include <optional>
#include <string>

namespace facsmap::test {

/// FACSMAP_DATA if set, else ../shared/data beside the source tree or the working directory.
std::optional<std::filesystem::path> sharedDataDir();

/// In a test body: binds `var` to the shared data directory, or skips the test saying it is absent.
#define FACSMAP_REQUIRE_DATA(var)                                                                                      \
    const auto var##_opt = ::facsmap::test::sharedDataDir();                                                           \
    if (!var##_opt) {                                                                                                  \
        GTEST_SKIP() << "shared data not found: set FACSMAP_DATA or put it at ../shared/data";                         \
    }                                                                                                                  \
    const std::filesystem::path var = *var##_opt

/// A fresh, empty directory under the system temp dir, removed when the object dies.
class ScratchDir {
  public:
    explicit ScratchDir(const std::string& tag);
    ~ScratchDir();
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;
    const std::filesystem::path& path() const { return path_; }
    std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

  private:
    std::filesystem::path path_;
};

} // namespace facsmap::test
