#pragma once
/// @file
/// The paths this process is writing and has not yet renamed into place: atomic files' temporaries and commands'
/// staging directories. A host that stops the process on a signal (the facsmap CLI on SIGINT/SIGTERM) calls
/// removePartialOutputs() first, so an interrupted run leaves neither half-written files nor staging directories,
/// and whatever was in place before stays as it was.

#include <cstddef>
#include <filesystem>
#include <functional>

namespace facsmap {

/// Registers `path` for the lifetime of the object (thread-safe). Move-only.
class PartialOutput {
  public:
    explicit PartialOutput(std::filesystem::path path);
    ~PartialOutput();
    PartialOutput(PartialOutput&& other) noexcept;
    PartialOutput& operator=(PartialOutput&&) = delete;
    PartialOutput(const PartialOutput&) = delete;
    PartialOutput& operator=(const PartialOutput&) = delete;

    /// Runs `publish` (the rename that puts the result in place) and unregisters the path, both while the registry
    /// is locked: removePartialOutputs() sees either the whole partial output or none of it, never a half-published
    /// one. Exceptions of `publish` propagate (the path stays registered).
    void publish(const std::function<void()>& publish);

  private:
    std::size_t id_ = 0; ///< 0: moved from or published
};

/// Removes every registered path (files and directories) and returns how many there were. Afterwards the registry
/// stays locked, so no other thread publishes or registers anything: call it only right before ending the process.
std::size_t removePartialOutputs() noexcept;

} // namespace facsmap
