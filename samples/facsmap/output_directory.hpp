#pragma once
// The commands' --out directories.

#include "facsmap/core/partial_outputs.hpp"

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace facsmap::cli {

/// Refuses, before any work, an output directory that cannot be made: the path or one of its ancestors exists and
/// is not a directory. (A long transfer used to run to its end and then fail creating the directory.)
/// @throws IoError naming the path that is in the way.
void checkOutputDirectory(const std::filesystem::path& directory);

/// Removes what killed runs left directly in `folder`: staging directories (".<name>.partial-<pid>-<n>") and
/// temporary files ("<name>.tmp-<pid>-<random>"). Without `owned`, those whose process is gone from this machine
/// (those of live processes stay: another run may be writing them). With `owned`, exactly those whose <name> it
/// accepts, whatever their pid: the caller owns those names (a batch shard its targets; a pid says nothing about a
/// process on another node of a cluster). Returns how many were removed; errors are ignored (a leftover is harmless,
/// only untidy).
std::size_t removeStalePartials(const std::filesystem::path& folder,
                                const std::function<bool(const std::string& name)>& owned = {});

/// An exclusive lock on one output path among processes: flock on "<parent>/.<name>.lock". Where the parent cannot
/// hold the lock file (not writable) there is no lock. Neither copied nor moved; released (file removed) on
/// destruction.
class OutputLock {
  public:
    /// @throws IoError naming `out` when another process holds it.
    explicit OutputLock(const std::filesystem::path& out);
    ~OutputLock();
    OutputLock(const OutputLock&) = delete;
    OutputLock& operator=(const OutputLock&) = delete;
    bool held() const noexcept { return fd_ >= 0; }

  private:
    int fd_ = -1;
    std::filesystem::path file_;
    std::optional<PartialOutput> partial_;
};

/// A command's results written beside --out first and moved in once all are complete, so a run that fails half way
/// (a full disk, an interrupt, a bad frame) leaves --out as it was: no rig without its shapes. The staging directory
/// is a hidden sibling of --out (same file system: the moves are renames). Files already in --out that this run does
/// not write are kept; the ones it writes are replaced. One process at a time writes an --out: the constructor takes
/// an exclusive lock (flock on a hidden ".<name>.lock" beside it, removed again by the destructor; the system drops
/// it when a process dies), and with the lock held it removes what killed runs of the same --out left. The staging
/// directory and the lock file are registered as partial outputs (facsmap/core/partial_outputs.hpp), so an
/// interrupted CLI removes them.
class StagedOutput {
  public:
    /// Takes the lock and creates the staging directory.
    /// @throws IoError when another process writes the same --out ("another facsmap process is writing it") or the
    ///         staging directory cannot be made.
    explicit StagedOutput(const std::filesystem::path& out);
    ~StagedOutput(); ///< removes the staging directory (and what a failed run left in it)
    StagedOutput(const StagedOutput&) = delete;
    StagedOutput& operator=(const StagedOutput&) = delete;

    /// Where to write: the staging directory (create subdirectories in it as needed).
    const std::filesystem::path& path() const noexcept { return staging_; }
    /// Moves every staged file into --out (creating it and its subdirectories), the names in `last` after all the
    /// others (a report that says the run is complete), then removes the staging directory. When --out does not exist
    /// yet, the staging directory is renamed to it: everything appears at once. Nothing is moved when a
    /// directory of --out stands where a result goes or a file where a result's directory goes.
    /// @throws IoError naming what is in the way, or the file that could not be moved.
    void commit(const std::vector<std::string>& last = {});

  private:
    void moveStagedIntoPlace(const std::vector<std::string>& last);

    std::filesystem::path out_;
    OutputLock lock_;
    std::filesystem::path staging_;
    std::optional<PartialOutput> partial_;
};

} // namespace facsmap::cli
