#include "facsmap/core/atomic_file.hpp"

#include "facsmap/core/error.hpp"

#include <unistd.h>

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

} // namespace

void writeFileAtomically(const std::filesystem::path& file, const std::function<void(std::ostream&)>& write,
                         bool binary) {
    const std::filesystem::path temp = temporaryNameFor(file);
    {
        std::ofstream out(temp, binary ? std::ios::out | std::ios::binary | std::ios::trunc
                                       : std::ios::out | std::ios::trunc);
        if (!out) {
            throw IoError(file, "cannot create temporary file " + temp.string() + " for writing");
        }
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
            out.close();
            removeQuietly(temp);
            throw IoError(file, "writing failed (disk full or I/O error)");
        }
        out.close();
        if (out.fail()) {
            removeQuietly(temp);
            throw IoError(file, "closing failed (disk full or I/O error)");
        }
    }
    std::error_code error;
    std::filesystem::rename(temp, file, error);
    if (error) {
        removeQuietly(temp);
        throw IoError(file, "cannot rename temporary file into place: " + error.message());
    }
}

} // namespace facsmap
