#pragma once
/// @file
/// The heat colour map of facsmap's images (fit-error maps, colour bars): matplotlib's "viridis", sampled at nine
/// evenly spaced stops (0, 1/8, ..., 1) and interpolated linearly in sRGB between them. Viridis is perceptually
/// uniform and its lightness rises monotonically from dark purple (0) through blue and green to yellow (1), so
/// "brighter = larger" holds in print and for colour-blind readers (unlike a red-green or rainbow map).

#include "facsmap/imaging/image_io.hpp"

namespace facsmap {

/// The colour of t in [0, 1] (values outside are clamped; NaN gives the colour of 0... callers mark missing data
/// themselves, e.g. grey).
Rgba8 heatColour(double t) noexcept;

/// heatColour(value / maxValue); maxValue <= 0 maps every value to 1.
Rgba8 heatColourOf(double value, double maxValue) noexcept;

/// Relative luminance (Rec. 709 weights on the sRGB values, 0..255) of a colour: what "monotone" is measured by.
double luminance(Rgba8 c) noexcept;

} // namespace facsmap
