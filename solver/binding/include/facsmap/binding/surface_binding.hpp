#pragma once
/// @file
/// Builds and evaluates the binding of binding.hpp (docs/METHOD.md section 3): every dense target point is bound to the
/// conformed template surface, and per frame the deformed template moves it. applyBinding is the CPU reference the
/// GPU player is tested against: it evaluates binding.hpp's formula in float, like the shader.

#include "facsmap/binding/binding.hpp"
#include "facsmap/core/mesh.hpp"

namespace facsmap {

struct BindingOptions {
    std::size_t nearestVertices = 8; ///< template vertices whose incident triangles are searched per point
    /// Falloff by distance to the template, as fractions of the template's bounding-box diagonal: weight 1 up to
    /// fadeStart, smooth (smoothstep) fade to 0 at fadeEnd.
    double fadeStart = 0.02;
    double fadeEnd = 0.08;
    /// A point whose closest template point lies on the template's border (neck cut, back of the head, mouth or eye
    /// opening) is not covered by the template: it fades to 0 already at this distance beyond the border, measured
    /// in the plane of the border triangle (so a point merely off the surface near the border fades by the distance
    /// falloff above, not by this one; same units as above).
    double boundaryFadeEnd = 0.01;
    unsigned threads = 0; ///< 0: hardware concurrency; the result does not depend on it
};

/// Binds every point of `densePoints` to the triangulated `conformedTemplate` (its faces are triangulated here):
/// closest point through a nanoflann k-d tree over the template vertices plus an exact point-triangle test on the
/// triangles around the nearest vertices, then barycentrics and offset refined (Newton) so that binding.hpp's
/// q = b0 x_a + b1 x_b + b2 x_c + d normalize(b0 n_a + b1 n_b + b2 n_c), with area-weighted vertex normals,
/// reproduces the point; the falloff weight as described in BindingOptions.
/// @throws InvalidInput when the template has no faces, or positions are non-finite.
Binding bindToSurface(const Mesh& conformedTemplate, const Positions& densePoints, const BindingOptions& options = {});

/// Binds the vertices of the target mesh like the overload above, then makes the binding agree with the target's
/// mesh neighbourhood: where the template has an opening the target has closed (closed lips or eyelids on a scan),
/// both sides of the template opening lie on the target's seam, and the closest point alone would let single seam
/// vertices follow the wrong lip. A vertex whose bound template point is far along the template surface from those
/// of most of its target neighbours, or on the other side of a template opening (each border loop is split into two
/// sides at its two farthest-apart vertices, the mouth or eye corners), is rebound to the closest point on the side
/// of its neighbours. A target without faces is bound by closest point only.
/// @throws InvalidInput when the template has no faces, or positions are non-finite or face indices out of range.
Binding bindToSurface(const Mesh& conformedTemplate, const Mesh& target, const BindingOptions& options = {});

/// Evaluates the binding for one frame (binding.hpp): positions p = p_rest + w (q(t) - q(0)); normals
/// n = normalize(n_rest + w (m(t) - m(0))) where m is the normalised interpolated template normal and n_rest the target's
/// own rest normal (or m(0) when `targetRestNormals` is empty). Template normals are supplied by the caller
/// (vertexNormals of the rest and deformed template), as the GPU computes them per frame. Float arithmetic;
/// multithreaded over fixed chunks, so the result is deterministic.
/// @throws InvalidInput when sizes do not match the binding.
void applyBinding(const Binding& binding, const Positions& targetRest, const Positions& targetRestNormals,
                  const Positions& restTemplate, const Positions& restTemplateNormals,
                  const Positions& deformedTemplate, const Positions& deformedTemplateNormals, Positions& positions,
                  Positions& normals, unsigned threads = 0);

} // namespace facsmap
