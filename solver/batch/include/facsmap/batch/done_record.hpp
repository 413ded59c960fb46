#pragma once
/// @file
/// A target's done record (DIR/<id>/done.json): for every job that finished, a key that says what it was run with
/// and the checksum of every file it wrote. A job whose key matches and whose files are all there with the same
/// checksums is skipped by a rerun; anything else runs it again. The record is rewritten atomically after each job,
/// so a run killed at any point leaves a record of exactly the jobs that completed.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace facsmap {

struct RecordedFile {
    std::string path; ///< relative to the target folder, '/'-separated
    std::uint64_t checksum = 0;
    bool operator==(const RecordedFile&) const = default;
};

struct JobRecord {
    std::string job;
    std::string key;
    std::vector<RecordedFile> files; ///< sorted by path
    bool operator==(const JobRecord&) const = default;
};

struct DoneRecord {
    std::vector<JobRecord> jobs;
    /// The record of `job`, or nullptr.
    const JobRecord* find(const std::string& job) const;
    /// Replaces (or adds) the record of record.job.
    void put(JobRecord record);
    /// Drops the record of `job` (it is about to be rerun: its old files are no longer trusted).
    void drop(const std::string& job);
};

/// The record of a folder: an empty one when the file is missing or unreadable (a rerun then redoes everything,
/// which is always safe).
DoneRecord readDoneRecord(const std::filesystem::path& file);

/// Writes the record atomically, its jobs in name order (so the file does not depend on the order jobs were redone in).
/// @throws IoError naming the file.
void writeDoneRecord(const std::filesystem::path& file, const DoneRecord& record);

/// Checksums every regular file under `folder / sub` (sub = "" for files directly in `folder`, not recursing then)
/// and returns them with paths relative to `folder`, sorted. @throws IoError for a file that cannot be read.
std::vector<RecordedFile> checksumFiles(const std::filesystem::path& folder, const std::string& sub,
                                        const std::vector<std::string>& skip = {});

/// True when every file of the record exists under `folder` with its checksum.
bool filesIntact(const std::filesystem::path& folder, const JobRecord& record);

} // namespace facsmap
