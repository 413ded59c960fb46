#include "facsmap/animation/stimuli.hpp"
#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace facsmap {
namespace {

StimulusSpec pool(std::vector<std::string> aus) {
    StimulusSpec spec;
    spec.aus = std::move(aus);
    return spec;
}

const std::vector<std::string> kPool = {"AU1",  "AU2",  "AU4",  "AU5",  "AU6",  "AU7",  "AU9",  "AU10",
                                        "AU12", "AU15", "AU17", "AU20", "AU25", "AU26", "AU27", "AU45"};

TEST(Stimuli, TrialDependsOnSeedAndNumberOnly) {
    const StimulusSpec spec = pool(kPool);
    const Recipe a = stimulusTrial(spec, 7, 1234, "t");
    // Made after other trials or alone, in any order: the same events.
    for (std::uint64_t k = 0; k < 50; ++k) {
        (void)stimulusTrial(spec, 7, k, "other");
    }
    EXPECT_EQ(stimulusTrial(spec, 7, 1234, "t").events, a.events);
    EXPECT_NE(stimulusTrial(spec, 7, 1235, "t").events, a.events);
    EXPECT_NE(stimulusTrial(spec, 8, 1234, "t").events, a.events);
}

// The generator is ours from the bits up (SplitMix64, our real mapping), so these values are what every machine
// makes; a change here is a change of every published stimulus set and must be deliberate.
TEST(Stimuli, PinnedTrialIsTheSameEverywhere) {
    const Recipe trial = stimulusTrial(pool(kPool), 2012, 0, "stimulus_000000");
    std::ostringstream pinned;
    pinned << stimulusCsvRows(0, trial);
    EXPECT_EQ(pinned.str(), "0,stimulus_000000,2,AU1,0.2617,0.6143,0.6426,0.4228,1.342,1.1734,0.2428\n"
                            "0,stimulus_000000,2,AU26,0.1485,0.5922,0.6839,0.4413,1.1621,0.8136,0.0723\n");
}

TEST(Stimuli, EveryTrialIsAValidRecipeInsideTheClip) {
    const StimulusSpec spec = pool(kPool);
    for (std::uint64_t k = 0; k < 5000; ++k) {
        const Recipe trial = stimulusTrial(spec, 3, k, "t");
        ASSERT_NO_THROW(validateRecipe(trial)) << "trial " << k;
        ASSERT_GE(trial.events.size(), 1U);
        ASSERT_LE(trial.events.size(), 1U + spec.countTrials);
        std::set<std::string> seen;
        std::size_t lastIndex = 0;
        for (const AuEvent& event : trial.events) {
            const auto it = std::find(kPool.begin(), kPool.end(), event.au);
            ASSERT_NE(it, kPool.end());
            const auto index = static_cast<std::size_t>(it - kPool.begin());
            ASSERT_TRUE(seen.empty() || index > lastIndex) << "AUs listed in pool order, once each";
            lastIndex = index;
            seen.insert(event.au);
            const CurveParams& p = event.params;
            EXPECT_GE(p.onsetLatency, 0.0);
            EXPECT_GE(p.peakLatency - p.onsetLatency, spec.gap - 1e-4);
            EXPECT_GE(p.offsetLatency - p.peakLatency, spec.gap - 1e-4);
            EXPECT_LE(p.offsetLatency, spec.duration + 1e-4);
            EXPECT_LT(p.peakLatency + p.sustainment, p.offsetLatency);
            EXPECT_GE(p.peakAmplitude, spec.amplitude.min);
            EXPECT_LE(p.peakAmplitude, spec.amplitude.max);
            EXPECT_GE(p.acceleration, spec.acceleration.min);
            EXPECT_LE(p.acceleration, spec.acceleration.max);
        }
    }
}

TEST(Stimuli, AuCountFollowsTheBinomial) {
    const StimulusSpec spec = pool(kPool);
    std::map<std::size_t, int> histogram;
    double sum = 0.0;
    const int n = 20000;
    std::map<std::string, int> perAu;
    for (int k = 0; k < n; ++k) {
        const Recipe trial = stimulusTrial(spec, 11, static_cast<std::uint64_t>(k), "t");
        ++histogram[trial.events.size()];
        sum += static_cast<double>(trial.events.size());
        for (const AuEvent& e : trial.events) {
            ++perAu[e.au];
        }
    }
    // 1 + Binomial(5, 0.4): mean 3, P(1 AU) = 0.6^5 = 0.0778, P(6) = 0.4^5 = 0.0102.
    EXPECT_NEAR(sum / n, 3.0, 0.03);
    EXPECT_NEAR(histogram[1] / static_cast<double>(n), 0.0778, 0.006);
    EXPECT_NEAR(histogram[6] / static_cast<double>(n), 0.0102, 0.003);
    EXPECT_EQ(histogram.count(7), 0U);
    // Every AU of the pool equally likely: 3 of 16 per trial on average.
    for (const std::string& au : kPool) {
        EXPECT_NEAR(perAu[au] / static_cast<double>(n), 3.0 / 16.0, 0.015) << au;
    }
}

TEST(Stimuli, SmallPoolCapsTheCount) {
    const StimulusSpec spec = pool({"AU12", "AU6"});
    for (std::uint64_t k = 0; k < 200; ++k) {
        EXPECT_LE(stimulusTrial(spec, 1, k, "t").events.size(), 2U);
    }
}

TEST(Stimuli, RecipeJsonRoundTrips) {
    const Recipe trial = stimulusTrial(pool(kPool), 5, 99, "stimulus_000099");
    const Recipe parsed = parseRecipe(recipeToJson(trial), "roundtrip");
    EXPECT_EQ(parsed.name, trial.name);
    auto sorted = [](std::vector<AuEvent> events) {
        std::sort(events.begin(), events.end(), [](const AuEvent& a, const AuEvent& b) { return a.au < b.au; });
        return events;
    };
    EXPECT_EQ(sorted(parsed.events), sorted(trial.events));
    // A recipe with two expressions and one AU twice (sequences) keeps both.
    const Recipe sequence = parseRecipe(R"({"name":"s","expressions":[
        {"start":0,"aus":{"AU12":{"onset":0,"amplitude":1,"peak":0.5,"offset":1}}},
        {"start":1,"aus":{"AU12":{"onset":0,"amplitude":0.5,"peak":0.5,"offset":1}}}]})",
                                        "sequence");
    EXPECT_EQ(parseRecipe(recipeToJson(sequence), "again").events, sequence.events);
}

TEST(Stimuli, CsvHasOneRowPerAu) {
    const Recipe trial = stimulusTrial(pool(kPool), 5, 3, "stimulus_000003");
    const std::string rows = stimulusCsvRows(3, trial);
    EXPECT_EQ(static_cast<std::size_t>(std::count(rows.begin(), rows.end(), '\n')), trial.events.size());
    EXPECT_EQ(rows.rfind("3,stimulus_000003," + std::to_string(trial.events.size()) + ",", 0), 0U);
    const std::string header = stimulusCsvHeader();
    EXPECT_EQ(std::count(header.begin(), header.end(), ','),
              std::count(rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(rows.find('\n')), ','));
}

TEST(Stimuli, BadSpecsAreRefused) {
    EXPECT_THROW(validateStimulusSpec(pool({})), InvalidInput);
    EXPECT_THROW(validateStimulusSpec(pool({"AU12", "au6"})), InvalidInput);
    EXPECT_THROW(validateStimulusSpec(pool({"AU12", "AU12"})), InvalidInput);
    StimulusSpec spec = pool(kPool);
    spec.amplitude = {0.5, 1.5};
    EXPECT_THROW(validateStimulusSpec(spec), InvalidInput);
    spec = pool(kPool);
    spec.acceleration = {2.0, 1.0};
    EXPECT_THROW(validateStimulusSpec(spec), InvalidInput);
    spec = pool(kPool);
    spec.duration = 0.2;
    EXPECT_THROW(validateStimulusSpec(spec), InvalidInput);
    spec = pool(kPool);
    spec.countProbability = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(validateStimulusSpec(spec), InvalidInput);
    spec = pool(kPool);
    spec.sustain = {0.0, 0.9};
    EXPECT_THROW(stimulusTrial(spec, 1, 1, "t"), InvalidInput);
}

} // namespace
} // namespace facsmap
