#pragma once
// What every fuzz target shares. A reader may refuse an input only with a facsmap::Error (the one hierarchy the CLI
// turns into one line); any other exception escapes LLVMFuzzerTestOneInput and aborts, which libFuzzer reports as a
// crash, as it does a sanitizer report, a hang or a run past the memory limit.

#include "facsmap/core/error.hpp"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

namespace facsmap::fuzz {

inline std::string_view text(const std::uint8_t* data, std::size_t size) {
    return {reinterpret_cast<const char*>(data), size};
}

// The file readers take paths: the input is written to one file per process (tmpfs where there is one), named with
// the extension the reader expects.
inline std::filesystem::path inputFile(const std::string& extension) {
    const char* tmp = std::getenv("TMPDIR");
    const std::filesystem::path folder = std::filesystem::exists("/dev/shm") ? "/dev/shm" : (tmp ? tmp : "/tmp");
    return folder / ("facsmap-fuzz-" + std::to_string(::getpid()) + extension);
}

inline const std::filesystem::path& writeInput(const std::filesystem::path& file, const std::uint8_t* data,
                                               std::size_t size) {
    std::FILE* out = std::fopen(file.c_str(), "wb");
    if (out == nullptr || (size > 0 && std::fwrite(data, 1, size, out) != size) || std::fclose(out) != 0) {
        std::perror("fuzz: cannot write the input file");
        std::abort();
    }
    return file;
}

// Runs `read`; a facsmap::Error is a refusal (fine), anything else escapes.
template <typename Read> void refusalsOnly(const Read& read) {
    try {
        read();
    } catch (const Error&) {
    }
}

} // namespace facsmap::fuzz
