#include "facsmap/io/landmarks_json.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "text_file.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>

namespace facsmap {

Landmarks readLandmarks(const std::filesystem::path& file) {
    const std::string text(detail::FileBytes(file).view());
    nlohmann::json json;
    try {
        json = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
        // nlohmann reports a byte offset; turn it into the line a person looks at.
        const std::size_t byte = std::min<std::size_t>(e.byte, text.size());
        const std::size_t line =
            1 + static_cast<std::size_t>(std::count(
                    text.begin(), text.begin() + static_cast<std::ptrdiff_t>(byte > 0 ? byte - 1 : 0), '\n'));
        throw IoError::atLine(file, line, std::string("malformed JSON: ") + e.what());
    } catch (const nlohmann::json::exception& e) {
        // A value the parser cannot hold (a number beyond double: out_of_range.406) has no syntax position.
        throw IoError(file, std::string("malformed JSON: ") + e.what());
    }
    if (!json.is_object()) {
        throw IoError(file, "landmarks file must hold a JSON object");
    }
    Landmarks landmarks;
    if (json.contains("units")) {
        if (!json["units"].is_string()) throw IoError(file, "\"units\" must be a string");
        landmarks.units = json["units"].get<std::string>();
    }
    if (!json.contains("landmarks") || !json["landmarks"].is_object()) {
        throw IoError(file, "no \"landmarks\" object");
    }
    for (const auto& [name, value] : json["landmarks"].items()) {
        const std::string where = "landmark '" + name + "'";
        if (!value.is_object()) {
            throw IoError(file, where + ": must be an object with \"vertex\" or \"position\"");
        }
        Landmark landmark;
        if (value.contains("vertex")) {
            const auto& vertex = value["vertex"];
            if (!vertex.is_number_integer() || vertex.get<long long>() < 0 ||
                vertex.get<long long>() > static_cast<long long>(std::numeric_limits<std::uint32_t>::max())) {
                throw IoError(file, where + ": \"vertex\" must be a non-negative integer, got " + vertex.dump());
            }
            landmark.vertex = static_cast<std::uint32_t>(vertex.get<long long>());
        }
        if (value.contains("position")) {
            const auto& position = value["position"];
            if (!position.is_array() || position.size() != 3) {
                throw IoError(file, where + ": \"position\" must be an array of 3 numbers, got " + position.dump());
            }
            Eigen::Vector3d point;
            for (int k = 0; k < 3; ++k) {
                if (!position[static_cast<std::size_t>(k)].is_number()) {
                    throw IoError(file, where + ": \"position\" must be an array of 3 numbers, got " + position.dump());
                }
                point[k] = position[static_cast<std::size_t>(k)].get<double>();
            }
            if (!point.allFinite()) {
                throw IoError(file, where + ": \"position\" is not finite");
            }
            landmark.position = point;
        }
        if (!landmark.vertex && !landmark.position) {
            throw IoError(file, where + ": has neither \"vertex\" nor \"position\"");
        }
        landmarks.byName.emplace(name, landmark);
    }
    return landmarks;
}

void writeLandmarks(const std::filesystem::path& file, const Landmarks& landmarks) {
    nlohmann::ordered_json json;
    json["units"] = landmarks.units;
    json["landmarks"] = nlohmann::ordered_json::object();
    for (const auto& [name, landmark] : landmarks.byName) {
        nlohmann::ordered_json entry = nlohmann::ordered_json::object();
        if (landmark.vertex) entry["vertex"] = *landmark.vertex;
        if (landmark.position) {
            entry["position"] = {(*landmark.position)[0], (*landmark.position)[1], (*landmark.position)[2]};
        }
        json["landmarks"][name] = entry;
    }
    // nlohmann prints doubles with enough digits to read back exactly.
    const std::string text = json.dump(2) + "\n";
    writeFileAtomically(
        file, [&text](std::ostream& out) { out << text; }, false);
}

} // namespace facsmap
