#pragma once
/// @file
/// The landmarks JSON format: {"units":"cm","landmarks":{"nose_tip":{"vertex":4857},"chin":{"position":[0,-7.6,10.4]}}}
/// (the types are in facsmap/core/landmarks.hpp).

#include "facsmap/core/landmarks.hpp"

#include <filesystem>

namespace facsmap {

/// Reads a landmarks JSON file.
/// @throws IoError naming the file (and the landmark) for unreadable files, malformed JSON (with line),
///         a missing "landmarks" object, a landmark with neither "vertex" nor "position", a negative or
///         non-integer vertex, a position that is not 3 finite numbers.
Landmarks readLandmarks(const std::filesystem::path& file);

/// Writes landmarks as JSON (atomically). @throws IoError when the file cannot be written.
void writeLandmarks(const std::filesystem::path& file, const Landmarks& landmarks);

} // namespace facsmap
