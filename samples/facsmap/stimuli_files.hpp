#pragma once
// The files of `facsmap stimuli`, shared by the command and its benchmark (bench_stimuli.cpp).

#include "facsmap/animation/stimuli.hpp"
#include "facsmap/core/progress.hpp"

#include <cstdint>
#include <filesystem>

namespace facsmap::cli {

/// Writes folder/stimulus_<k>.json for k = first .. first+count-1 (k zero-padded to at least 6 digits) and
/// folder/trials.csv, with plain writes: the caller makes them appear atomically (the command stages the folder).
/// @throws IoError naming a file that cannot be written.
void writeStimulusFiles(const StimulusSpec& spec, std::uint64_t seed, std::uint64_t first, std::uint64_t count,
                        const std::filesystem::path& folder, Progress* progress = nullptr);

} // namespace facsmap::cli
