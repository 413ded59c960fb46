#pragma once
/// @file
/// Output files appear whole or not at all: they are written under a temporary name in the same directory
/// and renamed over the target only when every byte was written.

#include <filesystem>
#include <functional>
#include <ostream>

namespace facsmap {

/// Writes `file` through `write`: the stream goes to "<file>.tmp-<pid>-<random>" in the same directory, and
/// on success that temporary file is renamed to `file` (atomic on POSIX file systems). `binary` opens the stream
/// in binary mode. On any failure the temporary file is removed and `file` is left as it was.
/// @throws IoError naming `file` when the temporary cannot be created, the stream fails, the rename fails,
///         or `write` throws (a facsmap::Error thrown by `write` is rethrown unchanged after the clean-up).
void writeFileAtomically(const std::filesystem::path& file, const std::function<void(std::ostream&)>& write,
                         bool binary = true);

} // namespace facsmap
