#include "facsmap/rig/facs_table.hpp"

#include <algorithm>
#include <utility>

namespace facsmap {

namespace {

struct Entry {
    const char* au;
    std::vector<std::pair<const char*, float>> shapes;
};

const std::vector<Entry>& ictTable() {
    // See the header for which rows are upstream's and which are ours (AU23, AU25, AU26).
    static const std::vector<Entry> table = {
        {"AU1", {{"browInnerUp_L", 1.0f}, {"browInnerUp_R", 1.0f}}},
        {"AU2", {{"browOuterUp_L", 1.0f}, {"browOuterUp_R", 1.0f}}},
        {"AU4", {{"browDown_L", 1.0f}, {"browDown_R", 1.0f}}},
        {"AU5", {{"eyeWide_L", 1.0f}, {"eyeWide_R", 1.0f}}},
        {"AU6", {{"cheekSquint_L", 1.0f}, {"cheekSquint_R", 1.0f}}},
        {"AU7", {{"eyeSquint_L", 1.0f}, {"eyeSquint_R", 1.0f}}},
        {"AU9", {{"noseSneer_L", 1.0f}, {"noseSneer_R", 1.0f}}},
        {"AU10", {{"mouthShrugUpper", 1.0f}}},
        {"AU11", {{"mouthUpperUp_L", 1.0f}, {"mouthUpperUp_R", 1.0f}}},
        {"AU12", {{"mouthSmile_L", 1.0f}, {"mouthSmile_R", 1.0f}}},
        {"AU15", {{"mouthFrown_L", 1.0f}, {"mouthFrown_R", 1.0f}}},
        {"AU16", {{"mouthLowerDown_L", 1.0f}, {"mouthLowerDown_R", 1.0f}}},
        {"AU17", {{"mouthShrugLower", 1.0f}}},
        {"AU18", {{"mouthPucker", 1.0f}}},
        {"AU20", {{"mouthStretch_L", 1.0f}, {"mouthStretch_R", 1.0f}}},
        {"AU23", {{"mouthPress_L", 1.0f}, {"mouthPress_R", 1.0f}}},
        {"AU24", {{"mouthPress_L", 1.0f}, {"mouthPress_R", 1.0f}}},
        {"AU25",
         {{"mouthLowerDown_L", 1.0f}, {"mouthLowerDown_R", 1.0f}, {"mouthUpperUp_L", 1.0f}, {"mouthUpperUp_R", 1.0f}}},
        {"AU26", {{"jawOpen", 0.5f}}},
        {"AU27", {{"jawOpen", 1.0f}}},
        {"AU45", {{"eyeBlink_L", 1.0f}, {"eyeBlink_R", 1.0f}}},
    };
    return table;
}

} // namespace

std::vector<std::string> ictFacsAuNames() {
    std::vector<std::string> names;
    for (const Entry& entry : ictTable()) {
        names.emplace_back(entry.au);
    }
    return names;
}

std::vector<ActionUnit> ictFacsTable(std::span<const std::string> shapeNames) {
    std::vector<ActionUnit> result;
    for (const Entry& entry : ictTable()) {
        ActionUnit unit{entry.au, {}};
        for (const auto& [shape, weight] : entry.shapes) {
            const auto it = std::find(shapeNames.begin(), shapeNames.end(), shape);
            if (it != shapeNames.end()) {
                unit.shapes.push_back(AuShapeWeight{static_cast<std::uint32_t>(it - shapeNames.begin()), weight});
            }
        }
        if (!unit.shapes.empty()) {
            result.push_back(std::move(unit));
        }
    }
    return result;
}

} // namespace facsmap
