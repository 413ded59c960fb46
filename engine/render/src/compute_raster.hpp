#pragma once
/// @file
/// ComputeRaster (module-private, engine/render): the offscreen renderer's compute rasteriser for dense targets, after
/// Schuetz, Kerbl and Wimmer's software rasterisation of point clouds (2021, 2022). Three passes a frame:
/// - clear: the slot's visibility buffer (one uint64 a pixel) filled with all ones (vkCmdFillBuffer);
/// - raster: one invocation a point (raster_points.comp: a camera-facing disc of the splat radius, the footprint the
///   graphics path's splats have) or a triangle (raster_triangles.comp: its covered pixel centres), each pixel kept by
///   one 64-bit atomicMin of depth << 32 | primitive index, so the nearest wins and ties go to the lower index:
///   the image does not depend on the order the invocations run in;
/// - resolve (raster_resolve_points.comp or raster_resolve_triangles.comp): one invocation a pixel shades what was kept (render_shading.glsl, the graphics
///   path's skin shading) and writes RGBA8 (sRGB encoded in the shader) straight into the slot's host-visible readback
///   buffer: no image, no copy.
/// No multisampling: silhouettes are aliased where the graphics path has 4x MSAA; everything else is the same
/// drawing (tests compare the two). Needs Context::int64Atomics().

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/compute_pipeline.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/playback/rig_asset.hpp"

#include <glm/glm.hpp>

#include <facsmap/rig/gpu_interface.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace facsmap {

struct RasterPush {
    FACSMAP_RASTER_PUSH_MEMBERS
};
static_assert(sizeof(RasterPush) == FACSMAP_RENDER_PUSH_BYTES + 16);

struct RasterParams {
    FACSMAP_RASTER_PARAMS_MEMBERS
};
static_assert(sizeof(RasterParams) == 60);

/// What the rasteriser draws and how it looks.
struct ComputeRasterSetup {
    std::uint32_t width = 0;
    std::uint32_t height = 0;
    std::uint32_t slots = 1;
    std::uint32_t primitives = 0;          ///< points, or triangles of `indices`
    const DeviceBuffer* indices = nullptr; ///< 3 vertex indices a triangle; null: points
    std::array<float, 3> albedo{};         ///< linear
    std::uint32_t background = 0;          ///< sRGB RGBA8 of an empty pixel
    bool cullBackfacing = true;            ///< points only
    float maxRadius = 8.0f;                ///< splat radius limit in pixels
    /// Where PositionNormalCompact vertices are quantised (the rig asset's positionBox()); none: compact vertices are
    /// refused.
    std::optional<PositionBox> compactBox;
};

class ComputeRaster {
  public:
    /// Why the rasteriser cannot draw width x height images on `context` (no 64-bit buffer atomics, or more pixels
    /// than one visibility binding of 8 bytes a pixel or one texel view holds), or empty when it can.
    static std::string unsupported(const Context& context, std::uint32_t width, std::uint32_t height);

    /// @throws VulkanError with unsupported()'s reason, or when the pipelines or buffers cannot be made
    ///         (OutOfDeviceMemory among them).
    ComputeRaster(const Context& context, const ComputeRasterSetup& setup);

    /// Records clear, raster and resolve of slot `slot` into `cmd`: the vertices at `vertices` (whole vertex buffer
    /// range, `format`), the camera in `push` (its primitives / floatNormals / size are filled in here), the pixels
    /// into `image` (width * height * 4 bytes, storage usage). Ends with compute writes made visible to the host.
    void record(vk::CommandBuffer cmd, std::uint32_t slot, const BufferRange& vertices, PlayerVertexFormat format,
                RasterPush push, const BufferRange& image) const;

    /// Bytes of device memory the rasteriser holds (visibility buffers and its parameters).
    vk::DeviceSize deviceBytes() const;

  private:
    static std::uint64_t maxPixels(const Context& context);
    static const ComputeRasterSetup& checked(const Context& context, const ComputeRasterSetup& setup);
    struct Slot {
        std::unique_ptr<DeviceBuffer> visibility;
        vk::raii::BufferView texels{nullptr}; ///< the visibility words as R32G32_UINT texels
        vk::raii::DescriptorSet raster{nullptr};
        vk::raii::DescriptorSet resolve{nullptr};
    };
    const Context* context_;
    ComputeRasterSetup setup_;
    ComputePipeline<RasterPush> raster_;
    ComputePipeline<RasterPush> resolve_;
    std::unique_ptr<DeviceBuffer> params_;
    std::vector<Slot> slots_;
};

} // namespace facsmap
