#pragma once
/// @file
/// The check picture of `facsmap landmarks`: the target drawn by the CPU rasteriser (software_raster.hpp; a point
/// cloud as shaded dots), seen from the front of the found face, with each found landmark as a dot coloured by its
/// confidence (green at 1, red at 0; a ring where the surface hides it) and its name beside it, so a person can check
/// them at a glance.

#include "facsmap/imaging/image_io.hpp"
#include "facsmap/core/mesh.hpp"

#include <Eigen/Core>

#include <span>
#include <string>
#include <vector>

namespace facsmap {

struct ImageLandmark {
    std::string name;
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    double confidence = 1.0; ///< 0..1
};

struct LandmarkImageOptions {
    std::uint32_t size = 640;
    /// World -> view rotation: the viewer looks down -Z of the rotated frame (software_raster.hpp).
    Eigen::Matrix3d view = Eigen::Matrix3d::Identity();
    /// Only target points within this distance of the landmarks' centroid are drawn and framed (a body's face);
    /// <= 0: all.
    double focusRadius = 0.0;
    std::string caption; ///< printed under the picture; may be empty
};

/// @throws InvalidInput when there are no landmarks, the target has no points near them, or size < 128.
Image renderLandmarkImage(const Mesh& target, std::span<const ImageLandmark> landmarks,
                          const LandmarkImageOptions& options);

} // namespace facsmap
