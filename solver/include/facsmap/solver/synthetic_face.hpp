#pragma once
/// @file
/// A procedural, clearly synthetic face with procedural AU shapes, so `facsmap demo` and the tests run with no data.
///
/// The face is the front of a head as a height field over a quad grid: ~20 cm tall (units cm), +Y up, +Z out of the
/// face, subject's right at -X. It has a nose, brow ridges, cheeks, lips and a chin; two eye openings and a mouth
/// opening (a slit between the lips) are holes in the grid, so the mesh has exactly four boundary loops (3 holes and
/// the outline). The shapes use ICT-FaceKit's names (eyeBlink_L, mouthSmile_R, jawOpen, ...) so the ICT FACS table
/// (facs_table.hpp) applies; _L is the subject's left (+X). Nothing here is measured from a person.

#include "facsmap/solver/landmarks.hpp"
#include "facsmap/solver/mesh.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace facsmap {

/// Proportions of the synthetic person, each a factor around 1 (allowed range [0.5, 1.5]).
struct SyntheticIdentity {
    double faceWidth = 1.0;  ///< width of the whole face
    double faceHeight = 1.0; ///< chin to forehead
    double noseSize = 1.0;   ///< nose length, width and protrusion
    double jawWidth = 1.0;   ///< width of the lower face and chin
    double eyeSpacing = 1.0; ///< distance between the eyes
    double eyeSize = 1.0;    ///< eye width and opening
    double mouthWidth = 1.0; ///< mouth corner to corner
    double depth = 1.0;      ///< how far the face bulges out (flat to round)
    bool operator==(const SyntheticIdentity&) const = default;
};

/// A different person for every seed (deterministic on every platform: no std distributions), each factor within
/// about 10-20 % of 1.
SyntheticIdentity syntheticIdentityFromSeed(std::uint64_t seed);

struct SyntheticFaceOptions {
    int resolution = 80;        ///< grid cells from chin to forehead (cells are roughly square); in [24, 2000]
    SyntheticIdentity identity; ///< proportions; see syntheticIdentityFromSeed
    double unitsPerCm = 1.0;    ///< coordinates are multiplied by this (10 for mm)
    std::string units = "cm";   ///< the name of the resulting unit, stored in the landmarks
    bool triangles = false;     ///< split every quad into two triangles
};

struct SyntheticFace {
    std::string name; ///< "synthetic-face ..." with its proportions, so it is never mistaken for data
    Mesh neutral;     ///< the face at rest
    std::vector<std::string> shapeNames; ///< ICT-style names of the procedural AU shapes
    std::vector<Positions> shapes;       ///< per shape: the full positions at the shape's peak, same topology
    /// Vertex landmarks: the ARCHITECTURE.md names (right_eye_outer, right_eye_inner, left_eye_inner, left_eye_outer,
    /// nose_tip, mouth_corner_right, mouth_corner_left, upper_lip_top_center, lower_lip_bottom_center, chin) plus
    /// right/left_upper_lid_center, right/left_lower_lid_center, mouth_upper_inner_center, mouth_lower_inner_center.
    Landmarks landmarks;
};

/// The names of the shapes makeSyntheticFace makes, in its order.
std::vector<std::string> syntheticShapeNames();

/// Makes the synthetic face and its shapes. Deterministic: the same options give the same bytes.
/// @throws InvalidInput for a resolution outside [24, 2000], an identity factor outside [0.5, 1.5] or not finite,
///         or a unitsPerCm that is not a positive finite number.
SyntheticFace makeSyntheticFace(const SyntheticFaceOptions& options = {});

} // namespace facsmap
