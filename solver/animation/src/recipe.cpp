#include "facsmap/animation/recipe.hpp"

#include "facsmap/core/error.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace facsmap {
namespace {

using Json = nlohmann::json;

// A problem found while parsing, before we know whether the caller wants InvalidInput (text) or IoError (file).
struct ParseProblem {
    std::string message;
    std::optional<std::size_t> line; // 1-based, for malformed JSON
};

std::string joined(std::span<const std::string> names) {
    std::string text;
    for (const std::string& name : names) {
        text += (text.empty() ? "" : ", ") + name;
    }
    return text.empty() ? "none" : text;
}

int auNumber(std::string_view name) { return std::stoi(std::string(name.substr(2))); }

// ---- Built-in recipes ----------------------------------------------------------------------------------------------
// EMFACS prototypes (docs/METHOD.md section 4). Hand-set timings for a ~2 s performance: onsets staggered by
// 0.05-0.15 s in the order the muscles usually recruit (e.g. AU6 follows AU12 in a Duchenne smile; the eyes open
// before the jaw drops in surprise), sad expressions slower (acceleration < 1), surprise and fear fast
// (acceleration > 1).

AuEvent ev(const char* au, double onset, double acceleration, double amplitude, double peak, double deceleration,
           double offset, double sustain) {
    return AuEvent{au, CurveParams{onset, acceleration, amplitude, peak, deceleration, offset, sustain}, 0.0};
}

const std::map<std::string, std::vector<AuEvent>, std::less<>>& builtinTable() {
    //                      onset  acc   amp   peak  dec   offset sustain
    static const std::map<std::string, std::vector<AuEvent>, std::less<>> table = {
        {"happiness",
         {ev("AU12", 0.10, 1.5, 0.85, 0.60, 1.0, 1.95, 0.50), ev("AU6", 0.25, 1.2, 0.60, 0.80, 1.0, 1.90, 0.40)}},
        {"sadness",
         {ev("AU1", 0.15, 0.8, 0.70, 0.85, 0.8, 2.00, 0.45), ev("AU4", 0.10, 0.8, 0.55, 0.80, 0.8, 1.95, 0.45),
          ev("AU15", 0.25, 0.7, 0.65, 0.95, 0.8, 2.00, 0.40)}},
        {"surprise",
         {ev("AU1", 0.05, 2.0, 0.90, 0.30, 1.0, 1.75, 0.70), ev("AU2", 0.05, 2.0, 0.85, 0.30, 1.0, 1.75, 0.70),
          ev("AU5", 0.02, 2.5, 0.80, 0.25, 1.2, 1.60, 0.60), ev("AU26", 0.10, 1.5, 0.70, 0.40, 1.0, 1.85, 0.60)}},
        {"fear",
         {ev("AU1", 0.05, 1.8, 0.80, 0.35, 1.0, 1.85, 0.60), ev("AU2", 0.05, 1.8, 0.60, 0.35, 1.0, 1.85, 0.60),
          ev("AU4", 0.10, 1.5, 0.55, 0.40, 1.0, 1.85, 0.60), ev("AU5", 0.02, 2.5, 0.90, 0.25, 1.2, 1.70, 0.60),
          ev("AU7", 0.15, 1.2, 0.40, 0.50, 1.0, 1.80, 0.50), ev("AU20", 0.15, 1.5, 0.75, 0.45, 1.0, 1.90, 0.60),
          ev("AU26", 0.20, 1.2, 0.50, 0.55, 1.0, 1.95, 0.50)}},
        {"anger",
         {ev("AU4", 0.05, 1.5, 0.85, 0.45, 0.8, 1.95, 0.70), ev("AU5", 0.10, 2.0, 0.60, 0.40, 1.0, 1.75, 0.60),
          ev("AU7", 0.15, 1.2, 0.70, 0.55, 1.0, 1.90, 0.60), ev("AU23", 0.20, 1.2, 0.75, 0.60, 1.0, 1.95, 0.60)}},
        {"disgust",
         {ev("AU9", 0.10, 1.3, 0.80, 0.55, 1.0, 1.90, 0.60), ev("AU15", 0.20, 1.0, 0.55, 0.65, 1.0, 1.95, 0.50),
          ev("AU16", 0.25, 1.0, 0.50, 0.70, 1.0, 1.95, 0.50)}},
    };
    return table;
}

// ---- JSON ----------------------------------------------------------------------------------------------------------

double number(const Json& object, const char* key, const std::string& where, std::optional<double> fallback) {
    const auto it = object.find(key);
    if (it == object.end()) {
        if (fallback) {
            return *fallback;
        }
        throw ParseProblem{where + ": missing \"" + key + "\"", {}};
    }
    if (!it->is_number()) {
        throw ParseProblem{where + ": \"" + key + "\" must be a number, got " + it->dump(), {}};
    }
    return it->get<double>();
}

void rejectUnknownKeys(const Json& object, std::initializer_list<const char*> known, const std::string& where) {
    for (auto it = object.begin(); it != object.end(); ++it) {
        const std::string& key = it.key(); // a named reference: clang 14 cannot capture a structured binding
        if (std::none_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) {
            std::string list;
            for (const char* k : known) {
                list += (list.empty() ? "" : ", ") + std::string(k);
            }
            throw ParseProblem{where + ": unknown key \"" + key + "\" (expected: " + list + ")", {}};
        }
    }
}

void parseAus(const Json& aus, double start, const std::string& where, std::vector<AuEvent>& events) {
    if (!aus.is_object()) {
        throw ParseProblem{where + ": \"aus\" must be an object of AU name -> parameters", {}};
    }
    for (const auto& [au, params] : aus.items()) {
        const std::string at = where + ", " + au;
        if (!isKnownAuName(au)) {
            throw ParseProblem{at + ": unknown AU name (expected a FACS code written AU<number>, e.g. AU12)", {}};
        }
        if (!params.is_object()) {
            throw ParseProblem{at + ": parameters must be an object", {}};
        }
        rejectUnknownKeys(params, {"onset", "acceleration", "amplitude", "peak", "deceleration", "offset", "sustain"},
                          at);
        CurveParams p;
        p.onsetLatency = number(params, "onset", at, {});
        p.acceleration = number(params, "acceleration", at, 1.0);
        p.peakAmplitude = number(params, "amplitude", at, {});
        p.peakLatency = number(params, "peak", at, {});
        p.deceleration = number(params, "deceleration", at, 1.0);
        p.offsetLatency = number(params, "offset", at, {});
        p.sustainment = number(params, "sustain", at, 0.0);
        events.push_back(AuEvent{au, p, start});
    }
}

void parseExpression(const Json& expression, const std::string& where, std::vector<AuEvent>& events) {
    if (!expression.is_object()) {
        throw ParseProblem{where + ": must be an object with \"aus\" or \"recipe\"", {}};
    }
    rejectUnknownKeys(expression, {"start", "aus", "recipe"}, where);
    const double start = number(expression, "start", where, 0.0);
    const bool hasAus = expression.contains("aus");
    const bool hasRecipe = expression.contains("recipe");
    if (hasAus == hasRecipe) {
        throw ParseProblem{where + ": needs exactly one of \"aus\" and \"recipe\"", {}};
    }
    if (hasAus) {
        parseAus(expression["aus"], start, where, events);
        return;
    }
    const Json& name = expression["recipe"];
    if (!name.is_string()) {
        throw ParseProblem{where + ": \"recipe\" must be the name of a built-in recipe", {}};
    }
    const auto& table = builtinTable();
    const auto it = table.find(name.get<std::string>());
    if (it == table.end()) {
        throw ParseProblem{where + ": unknown built-in recipe '" + name.get<std::string>() +
                               "' (built-ins: " + joined(builtinRecipeNames()) + ")",
                           {}};
    }
    for (AuEvent event : it->second) {
        event.start += start;
        events.push_back(std::move(event));
    }
}

Recipe parseOrThrowProblem(std::string_view text, std::string_view defaultName) {
    Json root;
    try {
        root = Json::parse(text.begin(), text.end());
    } catch (const Json::parse_error& e) {
        const std::size_t byte = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
        const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + byte, '\n'));
        throw ParseProblem{std::string("malformed JSON: ") + e.what(), line};
    } catch (const Json::exception& e) {
        // Not a syntax error but a value the parser cannot hold (a number beyond double: out_of_range.406).
        throw ParseProblem{std::string("malformed JSON: ") + e.what(), {}};
    }
    if (!root.is_object()) {
        throw ParseProblem{"a recipe must be a JSON object with \"expressions\" or \"aus\"", {}};
    }
    rejectUnknownKeys(root, {"name", "expressions", "aus"}, "recipe");
    Recipe recipe;
    recipe.name = std::string(defaultName);
    if (root.contains("name")) {
        if (!root["name"].is_string()) {
            throw ParseProblem{"\"name\" must be a string", {}};
        }
        recipe.name = root["name"].get<std::string>();
    }
    const bool hasExpressions = root.contains("expressions");
    if (hasExpressions == root.contains("aus")) {
        throw ParseProblem{"a recipe needs exactly one of \"expressions\" and \"aus\"", {}};
    }
    if (hasExpressions) {
        const Json& expressions = root["expressions"];
        if (!expressions.is_array()) {
            throw ParseProblem{"\"expressions\" must be an array", {}};
        }
        for (std::size_t i = 0; i < expressions.size(); ++i) {
            parseExpression(expressions[i], "expression " + std::to_string(i), recipe.events);
        }
    } else {
        parseAus(root["aus"], 0.0, "recipe", recipe.events);
    }
    try {
        validateRecipe(recipe);
    } catch (const InvalidInput& e) {
        throw ParseProblem{e.what(), {}};
    }
    return recipe;
}

std::optional<std::uint32_t> indexOf(std::span<const std::string> names, const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) {
        return std::nullopt;
    }
    return static_cast<std::uint32_t>(it - names.begin());
}

[[noreturn]] void throwLacks(const Recipe& recipe, const std::string& au, std::span<const std::string> availableAus) {
    throw InvalidInput("recipe '" + recipe.name + "' uses " + au +
                       " which the rig lacks (rig has: " + joined(availableAus) + ")");
}

} // namespace

bool isKnownAuName(std::string_view name) {
    if (name.size() < 3 || name.size() > 4 || name.substr(0, 2) != "AU" || name[2] == '0') {
        return false;
    }
    if (!std::all_of(name.begin() + 2, name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return false;
    }
    // FACS 2002 codes: main and miscellaneous action units 1-46 (3 and 40 are unused), head 51-58, eyes 61-64.
    const int n = auNumber(name);
    return (n >= 1 && n <= 46 && n != 3 && n != 40) || (n >= 51 && n <= 58) || (n >= 61 && n <= 64);
}

double Recipe::duration() const {
    double end = 0.0;
    for (const AuEvent& event : events) {
        end = std::max(end, event.start + event.params.offsetLatency);
    }
    return end;
}

std::vector<std::string> Recipe::requiredAus() const {
    std::set<std::string> unique;
    for (const AuEvent& event : events) {
        unique.insert(event.au);
    }
    std::vector<std::string> names(unique.begin(), unique.end());
    std::stable_sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
        const bool ka = isKnownAuName(a);
        const bool kb = isKnownAuName(b);
        if (ka && kb) {
            return auNumber(a) < auNumber(b);
        }
        return ka > kb; // unknown names (invalid recipes) last, in name order
    });
    return names;
}

void validateRecipe(const Recipe& recipe) {
    for (const AuEvent& event : recipe.events) {
        if (!isKnownAuName(event.au)) {
            throw InvalidInput("recipe '" + recipe.name + "': unknown AU name '" + event.au +
                               "' (expected a FACS code written AU<number>, e.g. AU12)");
        }
        if (!std::isfinite(event.start) || event.start < 0) {
            throw InvalidInput("recipe '" + recipe.name + "', " + event.au + ": start time " +
                               std::to_string(event.start) + " must be a finite number >= 0");
        }
        try {
            validateCurveParams(event.params, event.au);
        } catch (const InvalidInput& e) {
            throw InvalidInput("recipe '" + recipe.name + "': " + e.what());
        }
    }
}

std::vector<std::string> builtinRecipeNames() {
    std::vector<std::string> names;
    for (const auto& [name, events] : builtinTable()) {
        names.push_back(name);
    }
    return names;
}

Recipe builtinRecipe(std::string_view name) {
    const auto& table = builtinTable();
    const auto it = table.find(name);
    if (it == table.end()) {
        throw InvalidInput("unknown built-in recipe '" + std::string(name) +
                           "' (built-ins: " + joined(builtinRecipeNames()) + ")");
    }
    return Recipe{std::string(name), it->second};
}

Recipe parseRecipe(std::string_view jsonText, std::string_view origin, std::string_view defaultName) {
    try {
        return parseOrThrowProblem(jsonText, defaultName);
    } catch (const ParseProblem& problem) {
        std::string where(origin);
        if (problem.line) {
            where += ":" + std::to_string(*problem.line);
        }
        throw InvalidInput(where + ": " + problem.message);
    }
}

std::string recipeToJson(const Recipe& recipe) {
    // ordered_json keeps the keys in the order written (name first, the AUs of an expression in event order); numbers
    // are written shortest round-trip, so the text says exactly what plays.
    using Ordered = nlohmann::ordered_json;
    Ordered expressions = Ordered::array();
    std::set<std::string> inExpression;
    for (std::size_t i = 0; i < recipe.events.size(); ++i) {
        const AuEvent& event = recipe.events[i];
        if (i == 0 || event.start != recipe.events[i - 1].start || inExpression.count(event.au) != 0) {
            expressions.push_back(Ordered{{"start", event.start}, {"aus", Ordered::object()}});
            inExpression.clear();
        }
        const CurveParams& p = event.params;
        expressions.back()["aus"][event.au] =
            Ordered{{"onset", p.onsetLatency}, {"acceleration", p.acceleration}, {"amplitude", p.peakAmplitude},
                    {"peak", p.peakLatency},   {"deceleration", p.deceleration}, {"offset", p.offsetLatency},
                    {"sustain", p.sustainment}};
        inExpression.insert(event.au);
    }
    const Ordered root{{"name", recipe.name}, {"expressions", std::move(expressions)}};
    return root.dump(1) + "\n";
}

Recipe readRecipe(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        throw IoError(file, "cannot open the recipe file");
    }
    std::ostringstream buffer;
    buffer << in.rdbuf();
    if (in.bad()) {
        throw IoError(file, "cannot read the recipe file");
    }
    const std::string text = buffer.str();
    try {
        return parseOrThrowProblem(text, file.stem().string());
    } catch (const ParseProblem& problem) {
        if (problem.line) {
            throw IoError::atLine(file, *problem.line, problem.message);
        }
        throw IoError(file, problem.message);
    }
}

Recipe loadRecipe(const std::string& nameOrFile) {
    const auto& table = builtinTable();
    if (table.find(nameOrFile) != table.end()) {
        return builtinRecipe(nameOrFile);
    }
    std::error_code ec;
    if (std::filesystem::is_regular_file(nameOrFile, ec)) {
        return readRecipe(nameOrFile);
    }
    throw InvalidInput("recipe '" + nameOrFile + "' is neither a built-in (" + joined(builtinRecipeNames()) +
                       ") nor a readable JSON file");
}

void checkAgainst(const Recipe& recipe, std::span<const std::string> availableAus) {
    for (const std::string& au : recipe.requiredAus()) {
        if (!indexOf(availableAus, au)) {
            throwLacks(recipe, au, availableAus);
        }
    }
}

std::vector<float> auWeightsAt(const Recipe& recipe, std::span<const std::string> auOrder, double t) {
    std::vector<double> sums(auOrder.size(), 0.0);
    for (const AuEvent& event : recipe.events) {
        const auto index = indexOf(auOrder, event.au);
        if (!index) {
            throwLacks(recipe, event.au, auOrder);
        }
        sums[*index] += AuCurve(event.params, event.au).value(t - event.start);
    }
    std::vector<float> weights(auOrder.size());
    std::transform(sums.begin(), sums.end(), weights.begin(),
                   [](double w) { return static_cast<float>(std::clamp(w, 0.0, 1.0)); });
    return weights;
}

std::vector<PackedCurve> packRecipe(const Recipe& recipe, std::span<const std::string> auOrder) {
    validateRecipe(recipe);
    std::vector<PackedCurve> packed;
    packed.reserve(recipe.events.size());
    for (const AuEvent& event : recipe.events) {
        const auto index = indexOf(auOrder, event.au);
        if (!index) {
            throwLacks(recipe, event.au, auOrder);
        }
        packed.push_back(PackedCurve{AuCurve(event.params, event.au).segments(event.start), *index});
    }
    return packed;
}

} // namespace facsmap
