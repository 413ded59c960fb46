#pragma once
/// @file
/// Weights given by name, as a face tracker or a user gives them: AU names of the rig ("AU12") or the source's shape
/// names ("jawOpen", "mouthSmile_L"), resolved to a weight per AU or per shape in rig order (Player::setWeights,
/// `facsmap render --weights`).

#include <span>
#include <string>
#include <vector>

namespace facsmap {

struct NamedWeight {
    std::string name;
    float weight = 0.0f;
};

struct ResolvedWeights {
    bool shapes = false;        ///< true: one weight per shape (shape names given); false: one per AU
    std::vector<float> weights; ///< in rig order; names not given weigh 0
};

/// All AU names or all shape names (an empty list resolves to AU weights of 0). A name that is both an AU and a shape
/// counts as the AU.
/// @throws InvalidInput naming the first name the rig does not have ("'x' is neither an AU nor a shape of the rig"),
///         a name given twice, AU and shape names mixed, or a weight that is not finite.
ResolvedWeights resolveNamedWeights(std::span<const std::string> auNames, std::span<const std::string> shapeNames,
                                    std::span<const NamedWeight> weights);

} // namespace facsmap
