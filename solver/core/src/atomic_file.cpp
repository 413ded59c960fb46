#include "facsmap/core/atomic_file.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/partial_outputs.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <system_error>

namespace facsmap {
namespace {

std::filesystem::path temporaryNameFor(const std::filesystem::path& file) {
    // Process id plus a random suffix: two processes (or two threads) writing the same file never share a temp.
    std::random_device entropy;
    const unsigned long long suffix = (static_cast<unsigned long long>(entropy()) << 32U) ^ entropy();
    std::filesystem::path temp = file;
    temp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(suffix);
    return temp;
}

void removeQuietly(const std::filesystem::path& temp) {
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
}

// What a failed write says: the system's reason ("No space left on device") where it gave one.
std::string reasonOf(int cause) {
    return cause != 0 ? std::string(std::strerror(cause)) : std::string("disk full or I/O error");
}

} // namespace

void writeFileAtomically(const std::filesystem::path& file, const std::function<void(std::ostream&)>& write,
                         bool binary) {
    const std::filesystem::path temp = temporaryNameFor(file);
    PartialOutput partial(temp); // an interrupted process removes it (partial_outputs.hpp)
    {
        std::ofstream out(temp, binary ? std::ios::out | std::ios::binary | std::ios::trunc
                                       : std::ios::out | std::ios::trunc);
        if (!out) {
            throw IoError(file, "cannot create temporary file " + temp.string() + " for writing");
        }
        errno = 0; // so that a failed write below reports its own reason, not an earlier call's
        try {
            write(out);
            out.flush();
        } catch (const Error&) {
            out.close();
            removeQuietly(temp);
            throw;
        } catch (const std::exception& e) {
            out.close();
            removeQuietly(temp);
            throw IoError(file, std::string("writing failed: ") + e.what());
        }
        if (!out) {
            const int cause = errno; // the stream keeps no reason; errno still holds the failed write's
            out.close();
            removeQuietly(temp);
            throw IoError(file, "writing failed: " + reasonOf(cause));
        }
        out.close();
        if (out.fail()) {
            const int cause = errno;
            removeQuietly(temp);
            throw IoError(file, "closing failed: " + reasonOf(cause));
        }
    }
    std::error_code error;
    partial.publish([&] { std::filesystem::rename(temp, file, error); });
    if (error) {
        removeQuietly(temp);
        throw IoError(file, "cannot rename temporary file into place: " + error.message());
    }
}

} // namespace facsmap
