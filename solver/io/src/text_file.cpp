#include "text_file.hpp"

#include "facsmap/core/error.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <system_error>

namespace facsmap::detail {

FileBytes::FileBytes(const std::filesystem::path& file) {
    std::error_code error;
    if (std::filesystem::is_directory(file, error)) {
        throw IoError(file, "is a directory, not a file");
    }
    const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        throw IoError(file, std::string("cannot open for reading: ") + std::strerror(errno));
    }
    struct stat info {};
    if (::fstat(fd, &info) != 0) {
        const int code = errno;
        ::close(fd);
        throw IoError(file, std::string("cannot stat: ") + std::strerror(code));
    }
    size_ = static_cast<std::size_t>(info.st_size);
    if (size_ > 0) {
        void* mapped = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
        if (mapped == MAP_FAILED) {
            const int code = errno;
            ::close(fd);
            throw IoError(file, std::string("cannot map for reading: ") + std::strerror(code));
        }
        data_ = static_cast<const char*>(mapped);
    }
    ::close(fd); // the mapping stays valid without the descriptor
}

FileBytes::~FileBytes() {
    if (data_ != nullptr) {
        ::munmap(const_cast<char*>(data_), size_);
    }
}

} // namespace facsmap::detail
