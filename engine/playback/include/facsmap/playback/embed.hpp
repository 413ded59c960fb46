#pragma once
/// @file
/// The small embedding surface: what a host renderer needs to play facsmap rigs on its own Vulkan device, in one
/// header that includes only <vulkan/vulkan.h> (the C API), facsmap/core/error.hpp and the standard library: no
/// Vulkan-Hpp, no Eigen, no facsmap internals (tests/engine/embed_test.cpp fails to compile if it ever does).
/// Each type wraps the full API (facsmap/gpu/context.hpp, facsmap/playback/rig_asset.hpp, player.hpp, crowd.hpp),
/// whose headers state the formulas, the barrier contract and the vertex formats; their rules hold here unchanged:
///  - record(cmd, slot, ...) writes a frame's dispatches into the host's command buffer (no submit, no wait) and ends
///    them with a compute-write -> vertex-attribute-read barrier; before it the host has finished (its own fence)
///    every earlier use of the slot.
///  - Uploads: between beginUploads(cmd) and endUploads() every upload and initial copy (rigs, outputs' rest frames)
///    is recorded into the host's `cmd`; the host submits it and waits before endUploads() frees the staging. Outside
///    that window facsmap submits its uploads itself (and waits).
/// Lifetimes: an Engine outlives every Rig, Face and Crowd made on it; a Face or Crowd keeps its rigs' device data
/// alive (a Rig may go out of scope first).
/// Thread safety: one thread at a time per Engine and everything made on it; Rig is immutable once made.
/// Errors: facsmap::Error and its kinds (InvalidInput, IoError, ...); isDeviceLost / isOutOfDeviceMemory tell the
/// two Vulkan failures a host can act on.

#include "facsmap/core/error.hpp"

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace facsmap::embed {

/// The host's device, as facsmap::AdoptedDevice (facsmap/gpu/context.hpp) describes each member.
struct Device {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    std::uint32_t queueFamily = 0;
    std::uint32_t apiVersion = 0;
    bool timelineSemaphores = false;
    PFN_vkGetInstanceProcAddr getInstanceProcAddr = nullptr;
    PFN_vkGetDeviceProcAddr getDeviceProcAddr = nullptr;
    VkPipelineCache pipelineCache = VK_NULL_HANDLE;
    const VkAllocationCallbacks* allocator = nullptr;
};

/// Every requirement of playback the device and family do not meet, one phrase each (empty: all met).
std::vector<std::string> missingRequirements(const Device& device);

/// True for facsmap's DeviceLost (nothing on that device works again: destroy facsmap's objects, then the device).
bool isDeviceLost(const std::exception& e);
/// True for facsmap's OutOfDeviceMemory (the message names the sizes).
bool isOutOfDeviceMemory(const std::exception& e);

enum class VertexFormat {
    Packed, ///< 16 bytes: float x, y, z; normal as A2B10G10R10_SNORM_PACK32 at offset 12
    Float,  ///< 24 bytes: float x, y, z, nx, ny, nz
    /// 8 bytes: x, y, z as unorm16 over Rig::positionBox() (p = origin + q * extent / 65535; an R16G16B16A16_UINT
    /// or _UNORM attribute at offset 0 reads them), the normal as 16-bit octahedral in the fourth 16 bits
    /// (facsmap/rig/compact_vertex.hpp, gpu_interface.h; at most 0.95 degrees off)
    Compact,
};
std::uint32_t vertexStride(VertexFormat format);

/// A range of a host buffer (STORAGE_BUFFER and TRANSFER_DST usage; offset a multiple of
/// minStorageBufferOffsetAlignment) that frames are written into.
struct Output {
    VkBuffer buffer = VK_NULL_HANDLE;
    VkDeviceSize offset = 0;
    VkDeviceSize size = VK_WHOLE_SIZE;
};

/// An AU of the rig ("AU12") or a shape of its source ("jawOpen") and its weight in [0, 1].
struct Weight {
    std::string name;
    float weight = 0.0f;
};

class Rig;
class Face;
class Crowd;

/// facsmap on the host's device (a facsmap::Context that borrows it).
class Engine {
  public:
    /// @throws InvalidInput on null handles; facsmap::Error listing every unmet requirement.
    explicit Engine(const Device& device);
    ~Engine();
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;

    std::string deviceName() const;
    /// Device memory facsmap holds on the device now.
    std::uint64_t deviceBytes() const;
    /// Records every upload and initial copy into `cmd` (recording, from a pool of the device's queue family) until
    /// endUploads(). @throws InvalidInput when a window is open already.
    void beginUploads(VkCommandBuffer cmd);
    /// Frees the staging of the recorded uploads: call it once the host's submission of `cmd` has finished.
    /// @throws InvalidInput when no window is open.
    void endUploads();

  private:
    friend class Rig;
    friend class Face;
    friend class Crowd;
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// A rig file (.facsrig) on the device, uploaded once; any number of faces and crowds play it.
class Rig {
  public:
    /// @throws IoError / InvalidInput on an unreadable or malformed file (naming it); facsmap::Error on the device.
    Rig(Engine& engine, const std::filesystem::path& file, VertexFormat format = VertexFormat::Packed);
    ~Rig();
    Rig(const Rig&) = default;
    Rig& operator=(const Rig&) = default;

    std::uint32_t vertices() const;
    /// The target's triangles (3 vertex indices each, for the host's index buffer); empty for a point cloud.
    const std::vector<std::uint32_t>& triangles() const;
    /// The target's bounds at rest: min x, y, z, max x, y, z.
    std::array<float, 6> bounds() const;
    const std::vector<std::string>& auNames() const;
    const std::vector<std::string>& shapeNames() const;
    /// Device memory the rig holds.
    std::uint64_t deviceBytes() const;
    VertexFormat format() const;
    /// Where VertexFormat::Compact quantises positions: origin x, y, z, extent x, y, z (every frame lies inside).
    std::array<float, 6> positionBox() const;

  private:
    friend class Face;
    friend class Crowd;
    struct Impl;
    std::shared_ptr<const Impl> impl_;
};

/// One face playing a rig (a facsmap::Player without engine-owned outputs: the host's setOutputs come first).
class Face {
  public:
    /// @throws InvalidInput on slots outside 1..4; facsmap::Error on the device.
    explicit Face(const Rig& rig, std::uint32_t slots = 2);
    ~Face();
    Face(const Face&) = delete;
    Face& operator=(const Face&) = delete;

    /// A built-in recipe name ("happiness") or a recipe JSON file. @throws InvalidInput / IoError.
    void setRecipe(const std::string& nameOrFile);
    /// Live weights instead of the recipe, all AU names or all shape names. @throws InvalidInput.
    void setWeights(std::span<const Weight> weights);
    /// One output per slot, rig.vertices() * vertexStride bytes each. With `record`, the rest frames are copied by
    /// that host command buffer (no wait). @throws InvalidInput on a wrong count, offset or size.
    void setOutputs(std::span<const Output> outputs, VkCommandBuffer record = VK_NULL_HANDLE);
    /// The frame at time t (seconds on the recipe's clock) into `cmd` for `slot`. @throws InvalidInput.
    void record(VkCommandBuffer cmd, std::uint32_t slot, double t);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Many faces in one batch (a facsmap::Crowd): a fixed number of dispatches a frame whatever their number.
class Crowd {
  public:
    /// One face per entry (rigs may repeat). @throws InvalidInput; facsmap::Error on the device.
    explicit Crowd(std::span<const Rig> faces, std::uint32_t slots = 2);
    ~Crowd();
    Crowd(const Crowd&) = delete;
    Crowd& operator=(const Crowd&) = delete;

    std::uint32_t size() const;
    void setRecipe(std::uint32_t face, const std::string& nameOrFile);
    void setWeights(std::uint32_t face, std::span<const Weight> weights);
    /// The face's time for the next frames. @throws InvalidInput.
    void setTime(std::uint32_t face, double t);
    /// Bytes of one slot's output (every face) and where a face's vertices start in it.
    std::uint64_t outputBytes() const;
    std::uint64_t outputOffset(std::uint32_t face) const;
    /// One output per slot of outputBytes(); `record` as Face::setOutputs.
    void setOutputs(std::span<const Output> outputs, VkCommandBuffer record = VK_NULL_HANDLE);
    void record(VkCommandBuffer cmd, std::uint32_t slot);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace facsmap::embed
