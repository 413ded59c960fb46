#include "facsmap/imaging/colour_map.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace facsmap {
namespace {

// viridis at t = 0, 0.125, ..., 1 (matplotlib's _viridis_data, rounded to 8 bits).
constexpr std::array<std::array<std::uint8_t, 3>, 9> kViridis = {{
    {68, 1, 84},
    {72, 40, 120},
    {62, 74, 137},
    {49, 104, 142},
    {38, 130, 142},
    {31, 158, 137},
    {53, 183, 121},
    {109, 205, 89},
    {253, 231, 37},
}};

} // namespace

Rgba8 heatColour(double t) noexcept {
    if (!(t > 0.0)) {
        t = 0.0;
    }
    t = std::min(t, 1.0);
    const double x = t * static_cast<double>(kViridis.size() - 1);
    const auto i = std::min<std::size_t>(static_cast<std::size_t>(x), kViridis.size() - 2);
    const double f = x - static_cast<double>(i);
    Rgba8 c;
    auto mix = [&](int channel) {
        const double a = kViridis[i][static_cast<std::size_t>(channel)];
        const double b = kViridis[i + 1][static_cast<std::size_t>(channel)];
        return static_cast<std::uint8_t>(std::lround(a + f * (b - a)));
    };
    c.r = mix(0);
    c.g = mix(1);
    c.b = mix(2);
    c.a = 255;
    return c;
}

Rgba8 heatColourOf(double value, double maxValue) noexcept {
    return heatColour(maxValue > 0.0 ? value / maxValue : 1.0);
}

double luminance(Rgba8 c) noexcept { return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b; }

} // namespace facsmap
