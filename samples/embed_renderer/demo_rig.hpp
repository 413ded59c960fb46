#pragma once
// The built-in rig of the sample (no RIG argument): a smooth face-like cap in centimetres as the template, with five
// named shapes (jawOpen, mouthSmile_L/_R, cheekSquint_L/_R) grouped into AU6, AU12 and AU26, bound to a denser
// triangulated sampling of the same surface, made with facsmap's public binding API.

#include <facsmap/rig/rig.hpp>

namespace embed {

facsmap::Rig makeDemoRig();

} // namespace embed
