#pragma once
/// @file
/// Fold repair after the NICP's last stage (NonrigidOptions::foldRepairRounds has the measurements): the edges
/// within foldRings of a folded triangle's vertices are made foldStiffness times stiffer, so the patch around the
/// fold moves as one affine, which keeps its triangles oriented; then only the affines within foldRings + 2 are
/// solved again, the others held where they are: a few hundred unknowns and a small factorisation per iteration
/// instead of the whole system. A round can also fold the patch's free rim, so the fit with the fewest folds is
/// kept.

#include "nicp_fit.hpp"

#include "facsmap/core/mesh.hpp"
#include "facsmap/core/mesh_topology.hpp"

#include <cstddef>
#include <span>
#include <vector>

namespace facsmap {

/// Triangles of `current` turned over or collapsed against `rest` (triangleShape, as the fit report counts them).
/// Sets `folded` (one entry per vertex) to their vertices.
std::size_t countFolds(const Positions& rest, const Positions& current, std::span<const Triangle> triangles,
                       std::vector<bool>& folded);

/// NonrigidOptions' foldRepairRounds, foldRings and foldStiffness (the tuned values live there; rounds = 0 here).
struct FoldRepairRules {
    int rounds = 0;
    int rings = 0;
    double stiffness = 1.0;
};

/// Up to rules.rounds rounds at alpha (the last stage's) and beta; leaves `fit` at the round with the fewest folds.
/// `adjacency` is the template's vertex adjacency.
void repairFolds(NicpFit& fit, std::span<const Triangle> triangles, const VertexAdjacency& adjacency,
                 const FoldRepairRules& rules, double alpha, double beta);

/// One round's solve: the inner iterations on the affines of `patch` alone, the others held, at alpha and beta
/// with the system's current edge stiffness. Returns false, leaving the fit as it is, when the patch's
/// factorisation fails (the repair is an improvement, not a requirement).
bool repairPatch(NicpFit& fit, double alpha, double beta, const std::vector<bool>& patch);

} // namespace facsmap
