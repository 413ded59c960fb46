#pragma once
/// @file
/// Random facial-expression stimuli the way the reverse-correlation studies of Yu, Garrod and Schyns (2012) and
/// Jack et al. (2012) made them: per trial a random subset of AUs, each with a random time course from the six
/// temporal parameters (plus sustainment), all fitting in one clip.
///
/// Reproducible by construction: trial k of seed s is computed from (s, k) alone with SplitMix64 and our own
/// integer-to-real mapping (no std:: distribution, whose output the standard leaves to the library), so it is the
/// same on every machine, in any order, for any number of trials generated before it.
///
/// THE DISTRIBUTIONS ARE OURS (the papers give ranges, not every construction):
///   - AU count = 1 + Binomial(countTrials, countProbability), at most the pool size; the defaults (5, 0.4) give
///     1 to 6 AUs with median 3, the range and median the studies report;
///   - the AUs: a uniformly random subset of that size of the pool, listed in pool order;
///   - times: three uniform draws in [0, duration - 2 gap], sorted, are onset, peak - gap and offset - 2 gap, which
///     is uniform over every onset < peak < offset inside the clip with at least `gap` between them;
///   - sustainment: a uniform fraction (`sustain`) of peak..offset held at the peak;
///   - amplitude uniform, acceleration and deceleration log-uniform over their ranges;
///   - every value rounded to 4 decimals, so the files say exactly what was played.

#include "facsmap/animation/recipe.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace facsmap {

/// A closed range [min, max] of one random parameter.
struct ParameterRange {
    double min = 0.0;
    double max = 0.0;
    bool operator==(const ParameterRange&) const = default;
};

struct StimulusSpec {
    std::vector<std::string> aus;          ///< the pool, in the order trials list them
    std::uint32_t countTrials = 5;         ///< AU count = 1 + Binomial(countTrials, countProbability)
    double countProbability = 0.4;         ///< in [0, 1]
    double duration = 1.25;                ///< seconds; every AU is back at 0 by then
    double gap = 0.1;                      ///< seconds at least between onset, peak and offset
    ParameterRange amplitude{0.25, 1.0};   ///< within [0, 1]
    ParameterRange acceleration{0.5, 2.0}; ///< > 0, log-uniform
    ParameterRange deceleration{0.5, 2.0}; ///< > 0, log-uniform
    ParameterRange sustain{0.0, 0.5};      ///< fraction of peak..offset held at the peak, within [0, 0.5]
};

/// Checks the spec: a non-empty pool of known, distinct AU names; finite ranges with min <= max inside the limits
/// above; duration > 2 gap, gap >= 0.001 s (values are rounded to 0.0001). @throws InvalidInput naming the parameter.
void validateStimulusSpec(const StimulusSpec& spec);

/// Trial `trial` of seed `seed`: one expression starting at 0, named `name`. Valid by construction (validateRecipe).
/// @throws InvalidInput when the spec is invalid.
Recipe stimulusTrial(const StimulusSpec& spec, std::uint64_t seed, std::uint64_t trial, std::string name);

/// The CSV header of stimulusCsvRows.
std::string stimulusCsvHeader();

/// One CSV row per AU of the trial: trial,name,au_count,au,onset_latency,acceleration,peak_amplitude,peak_latency,
/// deceleration,offset_latency,sustainment (seconds, shortest round-trip decimals). The long form that a
/// reverse-correlation analysis pivots into one row per trial.
std::string stimulusCsvRows(std::uint64_t trial, const Recipe& recipe);

} // namespace facsmap
