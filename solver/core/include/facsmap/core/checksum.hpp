#pragma once
/// @file
/// The one 64-bit checksum of the project: the rig file's payload check (format version 2) and the batch's done
/// records. Not cryptographic: it finds truncated, damaged or swapped files, not a forger.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

namespace facsmap {

/// Four interleaved lanes over little-endian 64-bit words, each step lane = xorshift((lane ^ word) * prime). Every
/// step is a bijection of the lane, so any change confined to one word always changes the result; the lanes hide the
/// multiply latency, so it runs ~8x faster than byte-wise FNV-1a. The value is part of the rig file format: it never
/// changes.
std::uint64_t checksum64(std::span<const std::uint8_t> bytes) noexcept;

/// checksum64 of a whole file, read in blocks. @throws IoError naming the file when it cannot be read.
std::uint64_t fileChecksum(const std::filesystem::path& file);

/// 16 lower-case hex digits.
std::string checksumHex(std::uint64_t checksum);

} // namespace facsmap
