#pragma once
/// @file
/// Rig: everything playback needs for one target, and its versioned binary file (.facsrig).

#include "facsmap/binding/binding.hpp"
#include "facsmap/core/mesh.hpp"

#include <string>
#include <vector>

namespace facsmap {

/// One contribution of a source shape to an Action Unit: AU12 = 1.0 * mouthSmile_L + 1.0 * mouthSmile_R.
struct AuShapeWeight {
    std::uint32_t shape = 0; ///< index into Rig::shapeNames / Rig::shapeDisplacements
    float weight = 1.0f;
    bool operator==(const AuShapeWeight&) const = default;
};

struct ActionUnit {
    std::string name; ///< "AU12"
    std::vector<AuShapeWeight> shapes;
    bool operator==(const ActionUnit&) const = default;
};

struct Rig {
    std::string units = "cm";            ///< units of the target's coordinates
    Mesh target;                         ///< dense target neutral: positions and its own faces (none: point cloud)
    Positions templateNeutral;           ///< conformed template at rest (n x 3), in target units and pose
    Binding binding;                     ///< binding of every target vertex to the conformed template
    std::vector<std::string> shapeNames; ///< source shape names ("mouthSmile_L"), one per displacement set
    std::vector<Positions> shapeDisplacements; ///< per shape: n x 3 template-space displacement D_k
    std::vector<ActionUnit> actionUnits;       ///< AU -> shapes table (e.g. the ICT FACS table)
};

/// The names of the rig's AUs, in rig order (what recipes and named weights refer to).
inline std::vector<std::string> actionUnitNames(const Rig& rig) {
    std::vector<std::string> names;
    names.reserve(rig.actionUnits.size());
    for (const ActionUnit& au : rig.actionUnits) {
        names.push_back(au.name);
    }
    return names;
}

} // namespace facsmap
