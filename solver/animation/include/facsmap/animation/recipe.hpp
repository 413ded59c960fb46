#pragma once
/// @file
/// Expression recipes: named sets of AU curves on one clock, several AUs overlapping, several expressions in sequence.
///
/// Recipe JSON (times in seconds):
/// {
///   "name": "smile-then-surprise",                       // optional; default: the file's stem
///   "expressions": [                                      // played on one clock; each starts at its "start"
///     {"start": 0.0, "aus": {
///        "AU12": {"onset": 0.1, "acceleration": 1.5, "amplitude": 0.8, "peak": 0.6,
///                 "deceleration": 1.0, "offset": 1.8, "sustain": 0.4},
///        "AU6":  {"onset": 0.2, "amplitude": 0.6, "peak": 0.7, "offset": 1.8}}},
///     {"start": 2.0, "recipe": "surprise"}              // a built-in recipe, shifted to start at 2.0 s
///   ]
/// }
/// Per AU: "onset", "amplitude", "peak", "offset" are required; "acceleration", "deceleration" default to 1 and
/// "sustain" to 0 (see curve.hpp for what they mean). An expression has "aus" or "recipe" (not both) and an optional
/// "start" (default 0). A file may instead give "aus" at the top level: one expression starting at 0.
/// Unknown keys are errors (they are typos more often than not).
/// AU names are FACS codes written AU<number> without leading zeros (AU1 ... AU46, head and eye codes AU51 ... AU64).

#include "facsmap/animation/curve.hpp"

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace facsmap {

/// One AU curve placed on the recipe's clock.
struct AuEvent {
    std::string au;     ///< "AU12"
    CurveParams params; ///< times relative to `start`
    double start = 0.0; ///< seconds on the recipe's clock
    bool operator==(const AuEvent&) const = default;
};

struct Recipe {
    std::string name;
    std::vector<AuEvent> events;

    /// The time after which every AU is back at 0: max(start + offset latency); 0 for an empty recipe.
    double duration() const;
    /// The distinct AU names the recipe uses, sorted by AU number.
    std::vector<std::string> requiredAus() const;
};

/// True when `name` is a FACS AU code we know, written AU<number> (AU12, not au12 or AU012).
bool isKnownAuName(std::string_view name);

/// Checks every event: a known AU name, valid curve parameters, a finite start >= 0.
/// @throws InvalidInput naming the recipe, the AU and the parameter.
void validateRecipe(const Recipe& recipe);

/// The names of the built-in recipes: anger, disgust, fear, happiness, sadness, surprise.
std::vector<std::string> builtinRecipeNames();

/// A built-in recipe: the EMFACS prototypes of docs/METHOD.md section 4, each a ~2 s performance with staggered onsets.
/// @throws InvalidInput for an unknown name (the message lists the built-ins).
Recipe builtinRecipe(std::string_view name);

/// Parses recipe JSON text (format above). `origin` names the text in messages; `defaultName` is used when it has no
/// "name".
/// @throws InvalidInput for malformed JSON or any invalid content, naming `origin`.
Recipe parseRecipe(std::string_view jsonText, std::string_view origin, std::string_view defaultName = "recipe");

/// The recipe as JSON text in the format above: its name, then one expression per run of events with one start and
/// distinct AUs, every parameter written (shortest round-trip decimals). parseRecipe of it gives the same events (in
/// AU order within an expression).
std::string recipeToJson(const Recipe& recipe);

/// Reads a recipe JSON file. @throws IoError naming the file for unreadable files and for every problem in them.
Recipe readRecipe(const std::filesystem::path& file);

/// A built-in name (which wins over a file of the same name), else a JSON file. @throws InvalidInput when it is
/// neither; IoError from readRecipe.
Recipe loadRecipe(const std::string& nameOrFile);

/// Checks that every AU of the recipe is among `availableAus` (the rig's AUs).
/// @throws InvalidInput "recipe 'x' uses AU23 which the rig lacks (rig has: AU1, AU2, ...)".
void checkAgainst(const Recipe& recipe, std::span<const std::string> availableAus);

/// The weight of every AU of `auOrder` at time t: the sum of the recipe's events of that AU, clamped to [0, 1];
/// AUs the recipe does not use are 0.
/// @throws InvalidInput when the recipe uses an AU that `auOrder` lacks (as checkAgainst).
std::vector<float> auWeightsAt(const Recipe& recipe, std::span<const std::string> auOrder, double t);

/// One recipe event packed for the GPU: its curve on the recipe's clock and the index of its AU in the rig's order.
struct PackedCurve {
    CurveSegments curve;
    std::uint32_t au = 0;
};

/// Packs every event of the recipe for the playback shader (in event order).
/// @throws InvalidInput when the recipe uses an AU that `auOrder` lacks, or an event is invalid.
std::vector<PackedCurve> packRecipe(const Recipe& recipe, std::span<const std::string> auOrder);

} // namespace facsmap
