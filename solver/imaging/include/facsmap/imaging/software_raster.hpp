#pragma once
/// @file
/// A small CPU triangle rasteriser for report figures (fit-error maps of `facsmap conform`, landmark checks) that must
/// work without a GPU: orthographic camera, z-buffer, per-vertex colours interpolated across each triangle, shaded by
/// a fixed headlight (Lambert, two-sided, plus ambient). Not for animation: the Vulkan renderer does that.

#include "facsmap/imaging/image_io.hpp"
#include "facsmap/core/mesh.hpp"

#include <Eigen/Core>

#include <span>
#include <vector>

namespace facsmap {

/// World -> image: p_view = rotation * (p - centre); pixel x = width/2 + scale * p_view.x, y = height/2 - scale *
/// p_view.y, depth = p_view.z (larger = nearer the viewer, who looks down -Z of the view frame).
struct OrthographicCamera {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double scale = 1.0; ///< pixels per world unit
    std::uint32_t width = 512;
    std::uint32_t height = 512;

    /// (pixel x, pixel y, depth) of a world point.
    Eigen::Vector3d project(const Eigen::Vector3d& p) const;
};

/// The rotation of a view turned `yawDegrees` about +Y (positive: the viewer moves towards +X, i.e. sees the
/// subject's left side of a face looking down +Z) and then tilted `pitchDegrees` about +X.
Eigen::Matrix3d viewRotation(double yawDegrees, double pitchDegrees = 0.0);

/// A camera looking along -Z of `rotation`'s view frame that frames `positions` (all rows, or only `subset` when not
/// empty) with a `margin` fraction left free on each side.
/// @throws InvalidInput when there are no positions, a side is 0, or margin is outside [0, 0.45].
OrthographicCamera frameOrthographic(const Positions& positions, std::span<const std::uint32_t> subset,
                                     const Eigen::Matrix3d& rotation, std::uint32_t width, std::uint32_t height,
                                     double margin = 0.05);

struct RasterImage {
    Image image;
    std::vector<float> depth; ///< per pixel, row-major; -infinity where nothing was drawn
};

/// Draws the triangles with `colours` (one per vertex) over `background`.
/// @throws InvalidInput when colours.size() != positions.rows() or a triangle index is out of range.
RasterImage rasterize(const Positions& positions, std::span<const Triangle> triangles, std::span<const Rgba8> colours,
                      const OrthographicCamera& camera, Rgba8 background);

/// True when world point p is not hidden by what `raster` drew (its depth within `tolerance` world units of the
/// nearest surface, or nothing drawn there).
bool visibleIn(const RasterImage& raster, const OrthographicCamera& camera, const Eigen::Vector3d& p, double tolerance);

} // namespace facsmap
