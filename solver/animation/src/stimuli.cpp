#include "facsmap/animation/stimuli.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numeric>
#include <set>

namespace facsmap {
namespace {

// SplitMix64 (Steele, Lea and Flood 2014): a counter-based generator, so a trial's stream depends on (seed, trial)
// only. Its output is fixed by its definition, unlike std:: distributions.
class TrialRandom {
  public:
    TrialRandom(std::uint64_t seed, std::uint64_t trial) : state_(mix(mix(seed) ^ (trial * 0xD1B54A32D192ED03ULL))) {}

    std::uint64_t next() { return mix(state_ += 0x9E3779B97F4A7C15ULL); }
    /// In [0, 1): the top 53 bits, exactly representable.
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    double uniform(const ParameterRange& range) { return range.min + (range.max - range.min) * uniform(); }
    double logUniform(const ParameterRange& range) {
        return std::exp(std::log(range.min) + (std::log(range.max) - std::log(range.min)) * uniform());
    }
    /// In [0, n) for a small n (an AU pool): the 53-bit uniform scaled; its bias (< n / 2^53) is far below anything
    /// a trial could show.
    std::uint64_t below(std::uint64_t n) {
        return std::min<std::uint64_t>(static_cast<std::uint64_t>(uniform() * static_cast<double>(n)), n - 1);
    }

  private:
    static std::uint64_t mix(std::uint64_t z) {
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        return z ^ (z >> 31);
    }
    std::uint64_t state_;
};

double rounded(double value) { return std::round(value * 1e4) / 1e4; }

void checkRange(const ParameterRange& range, const char* name, double lowest, double highest) {
    if (!std::isfinite(range.min) || !std::isfinite(range.max) || range.min > range.max || range.min < lowest ||
        range.max > highest) {
        throw InvalidInput(std::string("stimuli: ") + name + " range [" + std::to_string(range.min) + ", " +
                           std::to_string(range.max) + "] must be finite, min <= max, within [" +
                           std::to_string(lowest) + ", " + std::to_string(highest) + "]");
    }
}

void appendNumber(std::string& text, double value) {
    std::array<char, 32> buffer{};
    const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
    text.append(buffer.data(), result.ptr);
}

} // namespace

void validateStimulusSpec(const StimulusSpec& spec) {
    if (spec.aus.empty()) {
        throw InvalidInput("stimuli: the AU pool is empty");
    }
    std::set<std::string> seen;
    for (const std::string& au : spec.aus) {
        if (!isKnownAuName(au)) {
            throw InvalidInput("stimuli: '" + au + "' is not a FACS AU code (expected AU<number>, e.g. AU12)");
        }
        if (!seen.insert(au).second) {
            throw InvalidInput("stimuli: " + au + " is in the AU pool twice");
        }
    }
    if (!(spec.countProbability >= 0.0 && spec.countProbability <= 1.0) || spec.countTrials > 64) {
        throw InvalidInput("stimuli: the AU count is 1 + Binomial(n, p) with n <= 64 and p in [0, 1]");
    }
    if (!(spec.gap >= 1e-3 && std::isfinite(spec.duration) && spec.duration > 2.0 * spec.gap)) {
        throw InvalidInput("stimuli: the duration (" + std::to_string(spec.duration) +
                           " s) must exceed twice the gap between onset, peak and offset (at least 0.001 s, got " +
                           std::to_string(spec.gap) + " s)");
    }
    checkRange(spec.amplitude, "amplitude", 0.0, 1.0);
    checkRange(spec.acceleration, "acceleration", 1e-3, 1e3);
    checkRange(spec.deceleration, "deceleration", 1e-3, 1e3);
    checkRange(spec.sustain, "sustain", 0.0, 0.5);
}

Recipe stimulusTrial(const StimulusSpec& spec, std::uint64_t seed, std::uint64_t trial, std::string name) {
    validateStimulusSpec(spec);
    TrialRandom random(seed, trial);
    std::uint64_t count = 1;
    for (std::uint32_t k = 0; k < spec.countTrials; ++k) {
        count += random.uniform() < spec.countProbability ? 1 : 0;
    }
    count = std::min<std::uint64_t>(count, spec.aus.size());
    // A partial Fisher-Yates shuffle picks the subset; listed in pool order so a trial reads like a FACS code.
    std::vector<std::size_t> order(spec.aus.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    for (std::size_t k = 0; k < count; ++k) {
        std::swap(order[k], order[k + random.below(order.size() - k)]);
    }
    std::sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(count));

    Recipe recipe;
    recipe.name = std::move(name);
    const double span = spec.duration - 2.0 * spec.gap;
    for (std::size_t k = 0; k < count; ++k) {
        std::array<double, 3> times{random.uniform() * span, random.uniform() * span, random.uniform() * span};
        std::sort(times.begin(), times.end());
        CurveParams p;
        p.onsetLatency = rounded(times[0]);
        p.peakLatency = rounded(times[1] + spec.gap);
        p.offsetLatency = rounded(times[2] + 2.0 * spec.gap);
        p.sustainment = rounded(random.uniform(spec.sustain) * (p.offsetLatency - p.peakLatency));
        p.peakAmplitude = rounded(random.uniform(spec.amplitude));
        p.acceleration = rounded(random.logUniform(spec.acceleration));
        p.deceleration = rounded(random.logUniform(spec.deceleration));
        recipe.events.push_back(AuEvent{spec.aus[order[k]], p, 0.0});
    }
    return recipe;
}

std::string stimulusCsvHeader() {
    return "trial,name,au_count,au,onset_latency,acceleration,peak_amplitude,peak_latency,deceleration,"
           "offset_latency,sustainment\n";
}

std::string stimulusCsvRows(std::uint64_t trial, const Recipe& recipe) {
    std::string text;
    for (const AuEvent& event : recipe.events) {
        const CurveParams& p = event.params;
        text += std::to_string(trial);
        text += ',';
        text += recipe.name;
        text += ',';
        text += std::to_string(recipe.events.size());
        text += ',';
        text += event.au;
        for (double value : {p.onsetLatency, p.acceleration, p.peakAmplitude, p.peakLatency, p.deceleration,
                             p.offsetLatency, p.sustainment}) {
            text += ',';
            appendNumber(text, value);
        }
        text += '\n';
    }
    return text;
}

} // namespace facsmap
