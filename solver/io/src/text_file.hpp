#pragma once
// Private helper of the readers: a whole file's bytes, memory-mapped read-only. Mapping (prefaulted) instead of
// reading into a fresh buffer saves the copy and, on VMs with costly page faults, most of the time of a read.

#include <filesystem>
#include <string_view>

namespace facsmap::detail {

class FileBytes {
  public:
    /// @throws IoError naming the file when it is missing, a directory or unreadable.
    explicit FileBytes(const std::filesystem::path& file);
    ~FileBytes();
    FileBytes(const FileBytes&) = delete;
    FileBytes& operator=(const FileBytes&) = delete;

    std::string_view view() const noexcept { return {data_, size_}; }

  private:
    const char* data_ = nullptr;
    std::size_t size_ = 0;
};

} // namespace facsmap::detail
