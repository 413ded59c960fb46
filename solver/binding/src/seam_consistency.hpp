#pragma once
// Private: the seam consistency of a binding to a target mesh.
//
// Where the conformed template has an opening that the target has closed (lips or eyelids resting on each other in
// the scan), both sides of the template opening lie on the target's seam, and the closest point alone binds seam
// vertices to one side or the other at random: when the opening moves apart, single vertices of one lip follow the
// other and the seam tears into spikes. The target's own mesh says which vertices belong together: two target
// neighbours are consistent when their anchors are close along the template surface too (an opening makes the
// template path between the lips go round the mouth corner) and not on the two sides of one opening (near a corner
// the way round is short; openingSides). A vertex that agrees with fewer of its neighbours than it could is rebound
// to the closest point near a neighbour's anchor, on that anchor's side, that agrees with most neighbours; repeated in
// vertex order (deterministic) until nothing changes. A target without an opening the template has keeps its
// closest-point binding: there every vertex agrees with its neighbours.

#include "template_surface.hpp"

#include "facsmap/binding/binding.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/core/mesh_topology.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <vector>

namespace facsmap::detail {

class SeamConsistency {
  public:
    // `binding` binds the vertices of `target` to `surface` (closest point); all three must outlive this.
    SeamConsistency(const TemplateSurface& surface, const Mesh& target, Binding& binding);

    // Rebinds the inconsistent vertices, pass after pass, until nothing changes. The result does not depend on
    // `threads` (0: the cores).
    void run(unsigned threads);

  private:
    struct Scratch;  // per thread
    struct Proposal; // what rebinding one vertex could gain

    Eigen::Vector3d point(std::size_t i) const;
    std::span<const std::uint32_t> adjacent(std::size_t i) const { return adjacency_.of(i); }
    double slack(std::uint32_t anchor) const;
    double radius(std::size_t i, std::size_t j, std::uint32_t from) const;
    int agreement(std::size_t i, std::uint32_t a, Scratch& scratch) const;
    void closestOnSide(const Eigen::Vector3d& p, std::uint32_t a, bool wholeOnly, const Scratch& scratch, double& best,
                       std::uint32_t& triangle, Eigen::Vector2d& bary) const;
    void closestNear(const Eigen::Vector3d& p, std::uint32_t a, Scratch& scratch, double& best, std::uint32_t& triangle,
                     Eigen::Vector2d& bary) const;
    Proposal propose(std::size_t i, Scratch& scratch) const;
    bool eligible(std::size_t i) const;
    void rebind(std::size_t i, const Proposal& proposal);

    const TemplateSurface& surface_;
    const Positions& points_;           // the target's vertices
    Binding& binding_;                  // one point per target vertex
    VertexAdjacency adjacency_;         // of the target's triangles
    std::vector<std::uint32_t> anchor_; // per target vertex: anchorOf its binding
    std::vector<int> side_;             // per template vertex: openingSides
};

} // namespace facsmap::detail
