#include "facsmap/rig/named_weights.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <cmath>

namespace facsmap {

ResolvedWeights resolveNamedWeights(std::span<const std::string> auNames, std::span<const std::string> shapeNames,
                                    std::span<const NamedWeight> weights) {
    std::vector<float> au(auNames.size(), 0.0f), shape(shapeNames.size(), 0.0f);
    std::vector<bool> given(auNames.size() + shapeNames.size(), false);
    bool aus = false, shapes = false;
    for (const NamedWeight& w : weights) {
        const auto a = std::find(auNames.begin(), auNames.end(), w.name);
        const auto j = std::find(shapeNames.begin(), shapeNames.end(), w.name);
        if (a == auNames.end() && j == shapeNames.end()) {
            throw InvalidInput("'" + w.name + "' is neither an AU nor a shape of the rig");
        }
        if (!std::isfinite(w.weight)) {
            throw InvalidInput("the weight of '" + w.name + "' is not finite");
        }
        const bool isAu = a != auNames.end();
        const std::size_t k = isAu ? static_cast<std::size_t>(a - auNames.begin())
                                   : auNames.size() + static_cast<std::size_t>(j - shapeNames.begin());
        if (given[k]) {
            throw InvalidInput("'" + w.name + "' is given twice");
        }
        given[k] = true;
        (isAu ? aus : shapes) = true;
        (isAu ? au[k] : shape[k - auNames.size()]) = w.weight;
    }
    if (aus && shapes) {
        throw InvalidInput("AU names and shape names are mixed; give one kind per frame");
    }
    return shapes ? ResolvedWeights{true, std::move(shape)} : ResolvedWeights{false, std::move(au)};
}

} // namespace facsmap
