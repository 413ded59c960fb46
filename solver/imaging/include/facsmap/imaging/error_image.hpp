#pragma once
/// @file
/// The fit-error figure of `facsmap conform`: the conformed template drawn by the CPU rasteriser
/// (software_raster.hpp), each vertex coloured by its distance to the target on the heat map (colour_map.hpp,
/// 0 = dark purple .. maxDistance and above = yellow; vertices without a distance grey), with a colour bar and
/// its scale under the face. CPU only, so conform keeps working without a GPU.

#include "facsmap/imaging/image_io.hpp"
#include "facsmap/core/mesh.hpp"

#include <Eigen/Core>

#include <span>
#include <vector>
#include <string>

namespace facsmap {

struct ErrorImageOptions {
    std::uint32_t size = 512; ///< the face is drawn in size x size pixels; the colour bar strip is added below
    /// World -> view rotation: the viewer looks down -Z of the rotated frame (software_raster.hpp).
    Eigen::Matrix3d view = Eigen::Matrix3d::Identity();
    std::string units;   ///< printed after the scale ("cm"); may be empty
    std::string caption; ///< printed above the bar (e.g. "RMS 0.12 P95 0.3"); may be empty
};

/// The colour of each distance as the figure and the error PLY show it: heatColourOf(d, maxDistance), grey where d
/// is not finite.
std::vector<Rgba8> errorColours(std::span<const double> distance, double maxDistance);

/// Renders `mesh` (its faces triangulated) coloured by `distance` (one per vertex; NaN = none) scaled to maxDistance.
/// @throws InvalidInput when distance.size() != mesh.vertexCount(), the mesh has no faces, or size < 64.
Image renderErrorImage(const Mesh& mesh, std::span<const double> distance, double maxDistance,
                       const ErrorImageOptions& options);

} // namespace facsmap
