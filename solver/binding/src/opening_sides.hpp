#pragma once
// Private: the sides of the template's openings (upper and lower lip, upper and lower eyelid), which the seam
// consistency must not let neighbouring target vertices straddle.

#include "template_surface.hpp"

#include <vector>

namespace facsmap::detail {

// The side of a template opening each template vertex near it lies on: -1 for none, else 2 * opening + side.
// An opening that a target can close (lips, eyelids) is a slit between two corners; its border loop is split at
// the two loop vertices farthest apart (the mouth or eye corners) into its two sides (upper and lower lip), and every
// vertex within `kBand` of the loop's corner-to-corner span, along the template surface, takes the side of the
// nearest loop vertex. Near the corners the two lips are close along the surface, so the surface distance alone does
// not tell them apart; the side does. Loops that are no slit (a neck cut) get sides too; there they only split one
// continuous surface along a line, and a target vertex across that line finds no closer point on the other side,
// so its binding stays as it is.
std::vector<int> openingSides(const TemplateSurface& surface);

// Whether anchors with these opening sides may belong to neighbouring target points: not on the two sides of one
// opening.
inline bool sidesAgree(int a, int b) { return a < 0 || b < 0 || a / 2 != b / 2 || a == b; }

} // namespace facsmap::detail
