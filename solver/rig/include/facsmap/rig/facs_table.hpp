#pragma once
/// @file
/// The AU -> source shapes table of ICT-FaceKit (its README), with our completions for the AUs it leaves unmapped
/// (docs/METHOD.md section 4).

#include "facsmap/rig/rig.hpp"

#include <span>
#include <string>
#include <vector>

namespace facsmap {

/// Builds the ICT FACS table over the shapes that exist in `shapeNames` (AuShapeWeight::shape indexes it).
/// Upstream: AU1 browInnerUp_L+R, AU2 browOuterUp_L+R, AU4 browDown_L+R, AU5 eyeWide_L+R, AU6 cheekSquint_L+R,
/// AU7 eyeSquint_L+R, AU9 noseSneer_L+R, AU10 mouthShrugUpper, AU11 mouthUpperUp_L+R, AU12 mouthSmile_L+R,
/// AU15 mouthFrown_L+R, AU16 mouthLowerDown_L+R, AU17 mouthShrugLower, AU18 mouthPucker, AU20 mouthStretch_L+R,
/// AU24 mouthPress_L+R, AU27 jawOpen, AU45 eyeBlink_L+R.
/// OUR choices for the AUs upstream leaves unmapped:
///   AU23 (lip tightener) = mouthPress_L+R (the nearest ICT shape: the lips narrow and press; mouthPucker would also
///        protrude them, which AU23 does not);
///   AU25 (lips part) = mouthLowerDown_L+R + mouthUpperUp_L+R;
///   AU26 (jaw drop) = 0.5 x jawOpen (a relaxed drop, where AU27 is the full stretch).
/// A shape missing from `shapeNames` is left out of its AU; an AU left with no shapes is left out of the table.
/// The AUs come in AU-number order.
std::vector<ActionUnit> ictFacsTable(std::span<const std::string> shapeNames);

/// Every AU of the table above, in AU-number order (what a rig transferred from ICT-FaceKit's 53 shapes has).
std::vector<std::string> ictFacsAuNames();

} // namespace facsmap
