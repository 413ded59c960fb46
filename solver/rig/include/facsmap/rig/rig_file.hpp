#pragma once
/// @file
/// The .facsrig file: a Rig in one versioned, checksummed, little-endian binary file that loads with bulk reads.
///
/// Layout (all integers little endian):
///   header, 32 bytes: magic "FACSRIG\0" | u32 version (2) | u32 section count | u64 payload bytes |
///                     u64 checksum of the payload (4-lane 64-bit-word multiply-xorshift;
///                     version 1 used byte-wise FNV-1a and is refused)
///   payload: sections, each u32 tag (four ASCII characters) | u32 0 | u64 size | size bytes
/// Sections: UNIT units, TPOS target positions, TFAC target faces (offsets + indices), TNRM target normals, TUVS
/// target texcoords, TMPL template neutral, BTRI binding triangles, BPTS bound points, SHPN shape names,
/// SHPD shape displacements, AUTB the AU table. Matrices are u64 rows | u64 cols | row-major f64; strings
/// u32 length | bytes. Unknown sections are skipped, so a later minor addition stays readable.

#include "facsmap/rig/rig.hpp"

#include <filesystem>

namespace facsmap {

inline constexpr std::uint32_t kRigFileVersion = 2;

/// Writes `rig` to `file` atomically (temporary file, then rename).
/// @throws IoError naming the file when it cannot be written; InvalidInput when the rig is inconsistent
///         (binding or displacements that do not match the template, AU shape indices out of range).
void writeRig(const std::filesystem::path& file, const Rig& rig);

/// Reads a rig written by writeRig.
/// @throws IoError naming the file and the byte offset when it cannot be read, is truncated, has the wrong magic,
///         an unsupported version, a checksum mismatch, a malformed or missing section, or inconsistent contents.
Rig readRig(const std::filesystem::path& file);

} // namespace facsmap
