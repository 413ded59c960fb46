#pragma once
/// @file
/// OffscreenRenderer: draws a rig's dense target straight from a vertex buffer on the device (a Player output:
/// no CPU copy between playback and drawing) into an offscreen image, and reads the pixels back.
///
/// - Triangulated targets are drawn indexed (the target's own faces, Faces::triangulate); point clouds (no faces)
///   as round camera-facing splats sized from the face frame's point spacing: one triangle per point around a disc
///   that the fragment shader cuts out, expanded in the vertex shader from gl_VertexIndex, which pulls the points
///   from the same buffer bound as a storage buffer (no instancing: lavapipe runs an instanced draw one instance at
///   a time, ~13 s a frame for 1M points; no gl_PointSize: its range is limited). The buffer then needs
///   STORAGE_BUFFER usage (Player outputs have it) and an offset that is a multiple of minStorageBufferOffsetAlignment.
/// - Dense targets (RendererOptions::rasterizer, Automatic: >= kComputeRasterPoints points or
///   >= kComputeRasterTriangles triangles on a device with 64-bit buffer atomics) are drawn by a compute rasteriser
///   instead (engine/render/src/compute_raster.hpp): the same discs and triangles and the same shading, kept per pixel
///   by a 64-bit atomicMin of depth and primitive and shaded by a resolve pass straight into the readback buffer, with
///   one-pixel holes between splats filled; no MSAA there. It reads the vertex buffer as a storage buffer (the
///   splats' rules for usage and offset apply), needs no graphics queue, and waits on `waitFor` at the compute stage.
/// - Colour: shading is done in linear light and written to an R8G8B8A8_SRGB attachment, so the hardware encodes
///   sRGB (and the MSAA resolve averages in linear where the implementation does so); pixels() therefore returns
///   sRGB-encoded RGBA8. Where R8G8B8A8_SRGB cannot be a multisampled colour attachment, R8G8B8A8_UNORM is used
///   and the fragment shader encodes sRGB itself (srgbEncodedInShader()).
/// - 4x MSAA (RendererOptions::samples, lowered to the largest supported count not above it), 32-bit float depth
///   (D32_SFLOAT, else D24_UNORM_S8_UINT, else D16_UNORM), resolved to one sample and copied to a host-visible buffer.
/// - Lighting: a key light (upper left of the camera) and a fill light (right, dimmer, cooler), both fixed to the
///   camera so every view is lit alike; skin-like material: wrapped diffuse with a warm subsurface tint where the
///   light wraps past the terminator, plus a soft Blinn-Phong specular; a little hemispheric ambient.
///
/// Synchronisation (one queue, the Context's):
/// - render() waits on `waitFor` (a binary semaphore the caller's producer signals, e.g. Player::submit's `signal`)
///   at the vertex-input stage. nextWaitSemaphore() hands out a semaphore owned by the renderer for that purpose:
///       const vk::Semaphore ready = renderer.nextWaitSemaphore();
///       const PlayerFrame f = player.submit(t, ready);
///       const RenderTicket ticket = renderer.render(player.output(f.slot).handle(), 0, player.format(), camera,
///       ready);
///   Each semaphore signalled must be waited on by the next render() call (binary semaphore rules).
/// - Without a semaphore, a barrier at the start of the render's command buffer makes compute-shader and transfer
///   writes of earlier submissions on the same queue visible to vertex input (same-queue submission order).
/// - A barrier at the end of the render's command buffer orders its vertex reads before any later compute or
///   transfer write on the queue, so the player may overwrite the buffer in its next frame safely (write-after-read).
/// - framesInFlight slots (each: MSAA colour, depth, resolve image, host-visible readback buffer, fence, timestamps,
///   command buffer recorded per render) so frame i's pixels are read on the CPU while frame i+1 renders. render()
///   waits only when it reuses a slot whose previous frame is still running; that frame's ticket then goes stale.
/// Nothing is allocated per frame; the Context must outlive the renderer; use it from one thread.

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/render/camera.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/frame_ring.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/rig/rig.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <memory>
#include <span>
#include <vector>

namespace facsmap {

class ComputeRaster;

/// How the renderer draws (RendererOptions::rasterizer).
enum class Rasterizer {
    Automatic, ///< compute for dense targets on a device with 64-bit atomics (kComputeRasterPoints...), else graphics
    Graphics,  ///< the graphics pipeline: triangles or splat triangles, 4x MSAA
    Compute,   ///< the compute rasteriser (compute_raster.hpp): 64-bit atomicMin visibility, then a resolve pass
};

/// The rasteriser Automatic picks: Compute when the device has 64-bit buffer atomics, the image fits one visibility
/// binding and the target is dense (at least kComputeRasterPoints points, or kComputeRasterTriangles triangles),
/// else Graphics, which keeps 4x MSAA where it is fast anyway. Measured on lavapipe (`facsmap bench render`,
/// README): 1M points 0.6 -> 10 fps, a 2.2M-triangle mesh 0.8 -> 12 fps, an 11k-vertex mesh alike either way.
inline constexpr std::size_t kComputeRasterPoints = 50'000;
inline constexpr std::size_t kComputeRasterTriangles = 250'000;

struct RendererOptions {
    std::uint32_t width = 1024;
    std::uint32_t height = 1024;
    std::uint32_t samples = 4;        ///< MSAA samples asked for (1, 2, 4, 8...); lowered to what the device has
    std::uint32_t framesInFlight = 2; ///< 1 to 4 readback slots
    /// Background colour as sRGB-encoded values in [0, 1] (what the pixels will hold), opaque.
    std::array<float, 3> background = {0.10f, 0.11f, 0.13f};
    /// Skin albedo in linear RGB.
    std::array<float, 3> albedo = {0.62f, 0.42f, 0.33f};
    /// Splat radius as a multiple of the face frame's point spacing (point clouds). 1.2 leaves ~1 % of a randomly
    /// sampled surface uncovered (exp(-pi 1.2^2)).
    float splatScale = 1.2f;
    /// Draw splats even for a target with faces (e.g. to look at the samples).
    bool forceSplats = false;
    /// Drop splats whose normal faces away from the camera (a closed scan's far side is hidden anyway; lavapipe's
    /// cost is per triangle). Turn off to see an open point cloud from behind.
    bool cullBackfacingSplats = true;
    Rasterizer rasterizer = Rasterizer::Automatic;
    /// The position box of the PositionNormalCompact frames this renderer draws (the Player's
    /// asset()->positionBox()). With it the renderer is the compute rasteriser, which alone decodes them (Graphics is
    /// refused), and draws compact frames only; without it compact frames are refused.
    std::optional<PositionBox> compactBox;
};

/// A submitted render: pixels() and milliseconds() take it back.
struct RenderTicket {
    std::uint32_t slot = 0;
    std::uint64_t serial = 0; ///< 1, 2, 3... in submission order (0: never rendered)
};

/// GPU milliseconds of a finished render (timestamps).
struct RenderTimes {
    double draw = 0.0;     ///< the render pass: clear, draw, MSAA resolve (compute: clear, raster and resolve passes)
    double readback = 0.0; ///< the copy of the resolved image into the host-visible buffer (compute: none, 0)
};

class OffscreenRenderer {
  public:
    /// Builds the pipelines, the index buffer (the target's faces triangulated) and the frame slots, and derives
    /// the face frame (camera.hpp faceFrameOf). The rig is not referenced afterwards.
    /// @throws InvalidInput on a rig with no target vertices, a non-finite rest position, a face index out of
    ///         range, a size of 0 or above maxImageDimension2D / maxFramebufferWidth / maxFramebufferHeight,
    ///         samples 0, or framesInFlight outside 1..4; VulkanError when neither vertex format can be read as
    ///         a vertex attribute, no colour or depth format qualifies, or a Vulkan call fails.
    OffscreenRenderer(const Context& context, const Rig& rig, const RendererOptions& options = {});
    ~OffscreenRenderer();
    OffscreenRenderer(const OffscreenRenderer&) = delete;
    OffscreenRenderer& operator=(const OffscreenRenderer&) = delete;

    /// The face frame of the rig the renderer was made with.
    const FaceFrame& faceFrame() const { return faceFrame_; }
    /// frameCamera(faceFrame(), options, width / height).
    /// @throws InvalidInput as frameCamera.
    Camera camera(const CameraOptions& options = {}) const;

    /// The semaphore the next render() should wait on (see the file comment); owned by the renderer.
    vk::Semaphore nextWaitSemaphore() const;

    /// Draws vertexCount() vertices of `format` read from `vertices` at `offset` (e.g. a Player output) with
    /// `camera`, into the next slot, and starts the readback. Waits on `waitFor` when given.
    /// @throws InvalidInput on a null buffer or an offset not a multiple of 4 (of minStorageBufferOffsetAlignment
    ///         for splats); VulkanError when splats would exceed maxStorageBufferRange, or on a failed call.
    RenderTicket render(vk::Buffer vertices, vk::DeviceSize offset, PlayerVertexFormat format, const Camera& camera,
                        vk::Semaphore waitFor = {});

    /// Waits for the render and returns its pixels: width() * height() * 4 bytes, RGBA (sRGB), rows top-down.
    /// Valid until the slot is reused (framesInFlight renders later).
    /// @throws InvalidInput on a stale or unknown ticket; VulkanError on a failed wait.
    std::span<const std::uint8_t> pixels(const RenderTicket& ticket) const;
    /// GPU times of a render (waits for it).
    /// @throws InvalidInput on a stale or unknown ticket; VulkanError when the results are not available.
    RenderTimes milliseconds(const RenderTicket& ticket) const;
    /// Waits for every render in flight.
    /// @throws VulkanError on a failed wait.
    void waitIdle() const;

    std::uint32_t width() const { return options_.width; }
    std::uint32_t height() const { return options_.height; }
    /// MSAA samples actually used.
    std::uint32_t samples() const { return samples_; }
    std::uint32_t framesInFlight() const { return ring_.size(); }
    std::uint32_t vertexCount() const { return vertexCount_; }
    /// Indices of the triangulated target (0 when drawn as splats).
    std::uint32_t indexCount() const { return indexCount_; }
    /// True when the target is drawn as splats (points).
    bool drawsSplats() const { return splats_; }
    /// The rasteriser in use (Graphics or Compute; Automatic resolved).
    Rasterizer rasterizer() const { return compute_ ? Rasterizer::Compute : Rasterizer::Graphics; }
    /// True when sRGB is encoded by the fragment shader (UNORM attachment) rather than by the attachment format.
    bool srgbEncodedInShader() const { return srgbInShader_; }
    /// Splat radius in target units.
    double splatRadius() const { return splatRadius_; }
    const RendererOptions& options() const { return options_; }

  private:
    struct Slot;
    struct Pipelines;
    void makeGraphics(const Context& context);
    std::unique_ptr<Slot> makeGraphicsSlot(const Context& context) const;
    void recordRenderPass(vk::CommandBuffer cmd, const Slot& slot, vk::Buffer vertices, vk::DeviceSize offset,
                          PlayerVertexFormat format, const Camera& camera) const;
    const Slot& checkedSlot(const RenderTicket& ticket) const;
    void record(std::uint32_t index, vk::Buffer vertices, vk::DeviceSize offset, PlayerVertexFormat format,
                const Camera& camera, bool waited);

    const Context* context_;
    RendererOptions options_;
    FaceFrame faceFrame_;
    std::uint32_t vertexCount_ = 0;
    std::uint32_t indexCount_ = 0;
    std::uint32_t samples_ = 1;
    bool splats_ = false;
    bool srgbInShader_ = false;
    double splatRadius_ = 0.0;
    vk::Format colorFormat_ = vk::Format::eUndefined;
    vk::Format depthFormat_ = vk::Format::eUndefined;
    std::unique_ptr<DeviceBuffer> indices_;
    vk::raii::RenderPass renderPass_{nullptr};
    std::unique_ptr<Pipelines> pipelines_;
    std::unique_ptr<ComputeRaster> compute_; ///< set when the compute rasteriser draws
    FrameRing ring_;
    std::vector<std::unique_ptr<Slot>> slots_; ///< what each slot of ring_ owns besides its command buffer and fence
    std::uint64_t serial_ = 0;
};

} // namespace facsmap
