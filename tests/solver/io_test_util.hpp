#pragma once
// Small helpers shared by the I/O tests: write a file into a scratch dir, check an IoError's location.

#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

namespace facsmap::test {

inline std::filesystem::path writeBytes(const std::filesystem::path& file, const std::string& bytes) {
    std::ofstream out(file, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return file;
}

/// Runs `read`, expects an IoError naming `file`, at `where`/`position` (position 0 = any), whose message contains
/// `words`.
inline void expectIoError(const std::function<void()>& read, const std::filesystem::path& file, IoError::Where where,
                          std::size_t position, const std::string& words) {
    try {
        read();
        ADD_FAILURE() << "no IoError for " << file << " (expected: " << words << ")";
    } catch (const IoError& e) {
        const std::string message = e.what();
        EXPECT_EQ(e.file(), file) << message;
        EXPECT_NE(message.find(file.string()), std::string::npos) << message;
        EXPECT_EQ(e.where(), where) << message;
        if (position != 0) {
            EXPECT_EQ(e.position(), position) << message;
        }
        EXPECT_NE(message.find(words), std::string::npos)
            << "message: " << message << "\nexpected to contain: " << words;
    }
}

} // namespace facsmap::test
