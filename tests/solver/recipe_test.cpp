#include "facsmap/core/error.hpp"
#include "facsmap/animation/recipe.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace facsmap {
namespace {

const char* kSequence = R"({
  "name": "smile-then-surprise",
  "expressions": [
    {"start": 0, "aus": {
      "AU6":  {"onset": 0.1, "acceleration": 1, "amplitude": 0.8, "peak": 0.6, "deceleration": 1, "offset": 1.8},
      "AU12": {"onset": 0.0, "amplitude": 0.9, "peak": 0.5, "offset": 1.7, "sustain": 0.4}}},
    {"start": 2.0, "recipe": "surprise"}
  ]
})";

std::string messageOf(const std::function<void()>& action) {
    try {
        action();
    } catch (const Error& e) {
        return e.what();
    }
    return "(no error)";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(Recipe, ParsesASequenceWithABuiltIn) {
    const Recipe recipe = parseRecipe(kSequence, "test");
    EXPECT_EQ(recipe.name, "smile-then-surprise");
    const Recipe surprise = builtinRecipe("surprise");
    ASSERT_EQ(recipe.events.size(), 2 + surprise.events.size());
    // nlohmann's object keeps keys in name order.
    EXPECT_EQ(recipe.events[0].au, "AU12");
    EXPECT_DOUBLE_EQ(recipe.events[0].params.sustainment, 0.4);
    EXPECT_DOUBLE_EQ(recipe.events[0].params.acceleration, 1.0); // default
    EXPECT_EQ(recipe.events[1].au, "AU6");
    EXPECT_DOUBLE_EQ(recipe.events[1].params.peakAmplitude, 0.8);
    for (std::size_t i = 0; i < surprise.events.size(); ++i) {
        EXPECT_EQ(recipe.events[2 + i].au, surprise.events[i].au);
        EXPECT_DOUBLE_EQ(recipe.events[2 + i].start, 2.0);
        EXPECT_EQ(recipe.events[2 + i].params, surprise.events[i].params);
    }
    EXPECT_NEAR(recipe.duration(), 2.0 + surprise.duration(), 1e-12);
    EXPECT_EQ(recipe.requiredAus(), (std::vector<std::string>{"AU1", "AU2", "AU5", "AU6", "AU12", "AU26"}));
}

TEST(Recipe, TopLevelAusAndFileStemAsName) {
    test::ScratchDir dir("recipe");
    const auto file = dir.path() / "wink.json";
    std::ofstream(file) << R"({"aus": {"AU45": {"onset": 0.1, "amplitude": 1, "peak": 0.2, "offset": 0.35}}})";
    const Recipe recipe = readRecipe(file);
    EXPECT_EQ(recipe.name, "wink");
    ASSERT_EQ(recipe.events.size(), 1u);
    EXPECT_EQ(recipe.events[0].au, "AU45");
    EXPECT_EQ(loadRecipe(file.string()).events, recipe.events);
    EXPECT_EQ(loadRecipe("fear").name, "fear");
}

TEST(Recipe, BuiltInsAreValidTwoSecondPerformances) {
    const auto names = builtinRecipeNames();
    EXPECT_EQ(names, (std::vector<std::string>{"anger", "disgust", "fear", "happiness", "sadness", "surprise"}));
    const std::map<std::string, std::vector<std::string>> prototypes = {
        {"happiness", {"AU6", "AU12"}},
        {"sadness", {"AU1", "AU4", "AU15"}},
        {"surprise", {"AU1", "AU2", "AU5", "AU26"}},
        {"fear", {"AU1", "AU2", "AU4", "AU5", "AU7", "AU20", "AU26"}},
        {"anger", {"AU4", "AU5", "AU7", "AU23"}},
        {"disgust", {"AU9", "AU15", "AU16"}}};
    for (const std::string& name : names) {
        const Recipe recipe = builtinRecipe(name);
        EXPECT_NO_THROW(validateRecipe(recipe)) << name;
        EXPECT_EQ(recipe.requiredAus(), prototypes.at(name)) << name;
        EXPECT_GE(recipe.duration(), 1.7) << name;
        EXPECT_LE(recipe.duration(), 2.3) << name;
        // Onsets are staggered, not all at once.
        double first = 1e9;
        double last = -1e9;
        for (const AuEvent& event : recipe.events) {
            first = std::min(first, event.params.onsetLatency);
            last = std::max(last, event.params.onsetLatency);
        }
        EXPECT_GT(last - first, 0.04) << name;
        // Something is visibly active in the middle of the performance.
        const auto aus = recipe.requiredAus();
        const auto weights = auWeightsAt(recipe, aus, 0.9);
        EXPECT_GT(*std::max_element(weights.begin(), weights.end()), 0.3f) << name;
    }
    // AU6 follows AU12 in the smile.
    const Recipe happiness = builtinRecipe("happiness");
    const auto onsetOf = [&](const std::string& au) {
        for (const AuEvent& e : happiness.events) {
            if (e.au == au) {
                return e.params.onsetLatency;
            }
        }
        return -1.0;
    };
    EXPECT_GT(onsetOf("AU6"), onsetOf("AU12"));
    EXPECT_TRUE(contains(messageOf([] { builtinRecipe("joy"); }), "happiness"));
}

TEST(Recipe, WeightsSumOverlappingEventsAndClamp) {
    Recipe recipe{"twice", {}};
    const CurveParams p{0.0, 1.0, 0.7, 0.5, 1.0, 1.5, 0.5};
    recipe.events.push_back(AuEvent{"AU12", p, 0.0});
    recipe.events.push_back(AuEvent{"AU12", p, 0.0});
    recipe.events.push_back(AuEvent{"AU4", p, 1.0});
    const std::vector<std::string> order{"AU1", "AU4", "AU12"};
    const auto atPeak = auWeightsAt(recipe, order, 0.5);
    EXPECT_FLOAT_EQ(atPeak[2], 1.0f); // 0.7 + 0.7 clamped
    EXPECT_FLOAT_EQ(atPeak[0], 0.0f);
    EXPECT_FLOAT_EQ(atPeak[1], 0.0f); // AU4 starts at 1.0
    const auto later = auWeightsAt(recipe, order, 1.5);
    EXPECT_FLOAT_EQ(later[1], 0.7f); // AU4 at its peak (1.0 + 0.5)
    EXPECT_FLOAT_EQ(later[2], 0.0f); // AU12 over
    const double t = 0.2;
    const double single = AuCurve(p).value(t);
    EXPECT_NEAR(auWeightsAt(recipe, order, t)[2], 2 * single, 1e-6);
    // The packed form carries the start offset and the AU index.
    const auto packed = packRecipe(recipe, order);
    ASSERT_EQ(packed.size(), 3u);
    EXPECT_EQ(packed[2].au, 1u);
    EXPECT_NEAR(evaluateSegments(packed[2].curve, 1.5f), 0.7f, 1e-6);
}

TEST(Recipe, ChecksAgainstTheRig) {
    const Recipe anger = builtinRecipe("anger");
    const std::vector<std::string> rig{"AU1", "AU4", "AU5", "AU7"};
    const std::string message = messageOf([&] { checkAgainst(anger, rig); });
    EXPECT_TRUE(contains(message, "recipe 'anger' uses AU23 which the rig lacks (rig has: AU1, AU4, AU5, AU7)"))
        << message;
    EXPECT_THROW(auWeightsAt(anger, rig, 0.5), InvalidInput);
    const std::vector<std::string> full{"AU4", "AU5", "AU7", "AU23"};
    EXPECT_NO_THROW(checkAgainst(anger, full));
}

TEST(Recipe, KnowsFacsNames) {
    for (const char* good : {"AU1", "AU12", "AU26", "AU45", "AU61"}) {
        EXPECT_TRUE(isKnownAuName(good)) << good;
    }
    for (const char* bad : {"AU3", "AU0", "AU012", "au12", "AU", "AU99", "AU12L", "mouthSmile_L", "AU40"}) {
        EXPECT_FALSE(isKnownAuName(bad)) << bad;
    }
}

std::string recipeWith(const std::string& au, const std::string& params) {
    return R"({"name":"bad","aus":{")" + au + R"(":)" + params + "}}";
}

TEST(Recipe, ReportsEachError) {
    const std::string ok = R"({"onset":0.1,"amplitude":0.5,"peak":0.5,"offset":1.0})";
    EXPECT_NO_THROW(parseRecipe(recipeWith("AU12", ok), "t"));

    auto expectError = [](const std::string& json, std::initializer_list<const char*> parts) {
        const std::string message = messageOf([&] { parseRecipe(json, "inline"); });
        for (const char* part : parts) {
            EXPECT_TRUE(contains(message, part)) << "missing '" << part << "' in: " << message;
        }
    };
    expectError(recipeWith("AU77", ok), {"inline", "AU77", "unknown AU"});
    expectError(recipeWith("smile", ok), {"smile", "unknown AU"});
    expectError(recipeWith("AU12", R"({"onset":-0.1,"amplitude":0.5,"peak":0.5,"offset":1.0})"),
                {"AU12", "onset latency", "negative"});
    expectError(recipeWith("AU12", R"({"onset":0.6,"amplitude":0.5,"peak":0.5,"offset":1.0})"),
                {"AU12", "peak latency"});
    expectError(recipeWith("AU12", R"({"onset":0.1,"amplitude":0.5,"peak":0.5,"offset":0.4})"),
                {"AU12", "offset latency"});
    expectError(recipeWith("AU12", R"({"onset":0.1,"amplitude":1.5,"peak":0.5,"offset":1.0})"),
                {"AU12", "peak amplitude", "[0, 1]"});
    expectError(recipeWith("AU12", R"({"onset":0.1,"amplitude":0.5,"peak":0.5,"offset":1.0,"acceleration":0})"),
                {"AU12", "acceleration"});
    expectError(recipeWith("AU12", R"({"onset":0.1,"amplitude":0.5,"offset":1.0})"), {"AU12", "missing \"peak\""});
    expectError(recipeWith("AU12", R"({"onset":0.1,"amplitude":0.5,"peak":0.5,"offset":1.0,"speed":2})"),
                {"unknown key \"speed\""});
    expectError(recipeWith("AU12", R"({"onset":"soon","amplitude":0.5,"peak":0.5,"offset":1.0})"),
                {"\"onset\" must be a number"});
    expectError(R"({"expressions":[{"start":1,"recipe":"joy"}]})", {"unknown built-in recipe 'joy'", "happiness"});
    expectError(R"({"expressions":[{"start":1}]})", {"expression 0", "exactly one"});
    expectError("{\"aus\":\n{\"AU1\": }", {"inline:2", "malformed JSON"});

    Recipe negativeStart{"neg", {AuEvent{"AU1", CurveParams{}, -1.0}}};
    EXPECT_TRUE(contains(messageOf([&] { validateRecipe(negativeStart); }), "start time"));
}

TEST(Recipe, FileErrorsNameTheFile) {
    test::ScratchDir dir("recipe");
    const auto file = dir.path() / "broken.json";
    std::ofstream(file)
        << "{\"aus\": {\n  \"AU12\": {\"onset\": 0.1, \"amplitude\": 2, \"peak\": 0.5, \"offset\": 1}}}";
    EXPECT_THROW(readRecipe(file), IoError);
    const std::string message = messageOf([&] { readRecipe(file); });
    EXPECT_TRUE(contains(message, "broken.json")) << message;
    EXPECT_TRUE(contains(message, "peak amplitude")) << message;
    const std::string missing = messageOf([&] { readRecipe(dir.path() / "nope.json"); });
    EXPECT_TRUE(contains(missing, "nope.json")) << missing;
    EXPECT_THROW(loadRecipe("no-such-recipe"), InvalidInput);
}

} // namespace
} // namespace facsmap
