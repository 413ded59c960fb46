#pragma once
/// @file
/// Camera framing for the offscreen renderer: a face frame (centre, forward, up, extents) derived from a rig, and
/// perspective cameras fitted to it for the front, three-quarter, profile and turntable views. No Vulkan here.
///
/// The face frame (faceFrameOf) is OUR reading of "framed on the face":
///  - region: the dense target vertices with a nonzero falloff weight (the part the template covers and moves);
///    all vertices when none has one;
///  - forward: the area-weighted mean normal of the conformed template surface (Rig::templateNeutral with the
///    binding's triangles), each triangle weighted by how far the rig's AU shapes move its corners: a template that
///    covers the whole head (ICT's skin region) has a plain mean normal near zero, the expressions move its face side
///    only. Flipped when the moving part lies clearly behind the template's centroid (an inward winding). Without
///    shapes: the plain area-weighted mean normal; without a template: the target's (faces, else its normals);
///    else +Z;
///  - up: the target's +Y when forward is not within ~45 degrees of it (ICT, Lee Perry-Smith head and MakeHuman are
///    all Y-up), and forward is then levelled (made orthogonal to +Y: the moving part of a face, jaw and lips, faces
///    down as well as forward, which tilts the mean normal by 20-35 degrees); otherwise the principal axis of the
///    region (largest spread across forward) made orthogonal to forward, signed towards +Y, else +Z;
///  - right = up x forward: the SUBJECT's left for a face looking along +Z with +Y up (ICT's +X);
///  - extents: the region's bounding box in (right, up, forward) coordinates; centre is that box's centre.
/// Units do not matter (cm, mm, dm): every distance is a multiple of the region's size.
///
/// Camera conventions: right-handed world, view matrix looks down the camera's -Z; the projection maps to Vulkan
/// clip space with depth 0 (near) .. 1 (far) and image y down, so +up is at the top of the image and pixel rows
/// come out top-down. Matrices are column-major float[16] (GLSL mat4 layout).

#include "facsmap/rig/rig.hpp"

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>

namespace facsmap {

/// Where a face is and how it is oriented, in target coordinates (see the file comment).
struct FaceFrame {
    Eigen::Vector3d center = Eigen::Vector3d::Zero();      ///< centre of the region's box
    Eigen::Vector3d right = Eigen::Vector3d::UnitX();      ///< unit, = up x forward
    Eigen::Vector3d up = Eigen::Vector3d::UnitY();         ///< unit
    Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();    ///< unit, out of the face
    Eigen::Vector3d halfExtents = Eigen::Vector3d::Ones(); ///< half sizes of the box along right, up, forward
    /// Typical distance between neighbouring target vertices: the mean spacing sqrt(pi / 8) r_8 implied by the
    /// distance r_8 to the 8th nearest neighbour, median over a strided sample of 128 vertices. The splat size of
    /// a point cloud.
    double pointSpacing = 0.0;
    std::size_t regionVertices = 0; ///< vertices in the region
};

/// The face frame of a rig's target.
/// @throws InvalidInput when the target has no vertices or a non-finite position.
FaceFrame faceFrameOf(const Rig& rig);

enum class CameraView {
    Front,        ///< looking at the face along -forward
    ThreeQuarter, ///< rotated 45 degrees about up, towards the subject's left (+right)
    Profile,      ///< rotated 90 degrees: the subject's left profile
    Turntable,    ///< rotated CameraOptions::turntableDegrees about up (0 = front, 90 = profile, 180 = back)
};

struct CameraOptions {
    CameraView view = CameraView::Front;
    double turntableDegrees = 0.0;    ///< Turntable only
    double verticalFovDegrees = 25.0; ///< in (0, 170)
    /// The face box fills 1/margin of the image along its tighter axis (>= 1).
    double margin = 1.15;
};

/// A perspective camera.
struct Camera {
    Eigen::Vector3d eye = Eigen::Vector3d(0, 0, 1);
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    Eigen::Vector3d up = Eigen::Vector3d::UnitY();
    double verticalFovDegrees = 25.0;
    double aspect = 1.0; ///< width / height
    double nearPlane = 0.1;
    double farPlane = 100.0;

    /// World -> camera (column-major).
    std::array<float, 16> viewMatrix() const;
    /// Camera -> Vulkan clip space (column-major; y down, depth 0..1).
    std::array<float, 16> projectionMatrix() const;
    /// projectionMatrix() * viewMatrix().
    std::array<float, 16> viewProjection() const;
    /// Pixel coordinates (x right, y down, origin at the top-left corner of the image, pixel centres at +0.5) of a
    /// world point in a width x height image; nullopt when it is not in front of the camera.
    std::optional<Eigen::Vector2d> project(const Eigen::Vector3d& world, std::uint32_t width,
                                           std::uint32_t height) const;
};

/// A camera looking at the face frame from the chosen view, at the distance where the whole face box fits the
/// image of aspect `aspect` (width / height) with the margin. Near and far planes enclose the box with room to
/// spare (far reaches 20 box sizes behind, so a body behind the face is drawn).
/// @throws InvalidInput on a non-positive or non-finite aspect, a field of view outside (0, 170) or margin < 1.
Camera frameCamera(const FaceFrame& frame, const CameraOptions& options, double aspect);

} // namespace facsmap
