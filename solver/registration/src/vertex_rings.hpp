#pragma once
/// @file
/// Vertices within a number of edge rings of a seed set (a template boundary, a fold): the reach of the NICP's
/// stiffer edges and of its fold repair.

#include "facsmap/core/mesh_topology.hpp"

#include <vector>

namespace facsmap {

/// Per vertex: true when it is at most `rings` edges from a vertex of `seed` (rings = 0: the seed itself).
/// `adjacency` has seed.size() vertices.
std::vector<bool> withinRings(const std::vector<bool>& seed, const VertexAdjacency& adjacency, int rings);

} // namespace facsmap
