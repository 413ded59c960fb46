#pragma once
/// @file
/// The one exception hierarchy of facsmap. Every error a user can cause derives from facsmap::Error,
/// so the CLI catches it at one place and prints one line.

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>

namespace facsmap {

/// Base of every facsmap exception.
class Error : public std::runtime_error {
  public:
    using std::runtime_error::runtime_error;
};

/// An argument or a piece of data that cannot be used (NaN, wrong topology, missing landmark...).
class InvalidInput : public Error {
  public:
    using Error::Error;
};

/// A file that cannot be read or written, or whose contents are malformed.
/// The message names the file and, where known, the line (text) or byte offset (binary).
class IoError : public Error {
  public:
    enum class Where { None, Line, Byte };

    IoError(const std::filesystem::path& file, const std::string& problem);
    IoError(const std::filesystem::path& file, std::size_t position, Where where, const std::string& problem);

    const std::filesystem::path& file() const noexcept { return file_; }
    std::size_t position() const noexcept { return position_; }
    Where where() const noexcept { return where_; }

    /// Convenience: the error at a 1-based text line.
    static IoError atLine(const std::filesystem::path& file, std::size_t line, const std::string& problem) {
        return IoError(file, line, Where::Line, problem);
    }
    /// Convenience: the error at a 0-based byte offset of a binary file.
    static IoError atByte(const std::filesystem::path& file, std::size_t offset, const std::string& problem) {
        return IoError(file, offset, Where::Byte, problem);
    }

  private:
    std::filesystem::path file_;
    std::size_t position_ = 0;
    Where where_ = Where::None;
};

/// A numerical failure: factorisation of a non-positive-definite matrix, non-finite input to a solver...
class SolverError : public Error {
  public:
    using Error::Error;
};

/// Runs `work` and rethrows an InvalidInput it throws with "name: " in front, so that the one-line error names the
/// file (or face) the offending input came from.
template <typename Work> auto namingInvalidInput(const std::string& name, const Work& work) -> decltype(work()) {
    try {
        return work();
    } catch (const InvalidInput& e) {
        throw InvalidInput(name + ": " + e.what());
    }
}

} // namespace facsmap
