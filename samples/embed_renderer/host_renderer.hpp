#pragma once
// The host application's Vulkan, as a small engine has it, in the plain C API: its own instance (API 1.1) with
// validation, synchronization validation and its own messenger, its device and queue, per-frame-slot vertex buffers
// that facsmap writes, a graphics pipeline that draws them into an offscreen image, and readbacks of every frame.
// Nothing here is facsmap's: main.cpp hands the device to facsmap (AdoptedDevice) and the vertex buffers to the player.

#include <facsmap/gpu/context.hpp>

#include <vulkan/vulkan.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace embed {

struct HostOptions {
    std::uint32_t width = 256;
    std::uint32_t height = 256;
    std::uint32_t slots = 2; ///< frames in flight: each slot has its own vertex buffer, image and command buffer
    bool validation = true;  ///< VK_LAYER_KHRONOS_validation with synchronization validation
};

/// What the draw shows: the target's triangles, framed by its bounds.
struct MeshView {
    std::vector<std::uint32_t> indices;
    std::array<float, 3> centre{};
    float halfExtent = 1.0f;
    std::uint32_t vertexStride = 16; ///< 16: position + A2B10G10R10 normal; 24: position + float normal
    /// Where each face's vertices start in a slot's vertex buffer (a crowd's outputOffset); empty: one face at 0.
    /// Several faces are drawn side by side on a grid, one draw each.
    std::vector<VkDeviceSize> faceOffsets;
};

class HostRenderer {
  public:
    explicit HostRenderer(const HostOptions& options);
    ~HostRenderer();
    HostRenderer(const HostRenderer&) = delete;
    HostRenderer& operator=(const HostRenderer&) = delete;

    /// The host's handles as facsmap takes them.
    facsmap::AdoptedDevice adopted() const;
    std::string deviceName() const;
    /// Whether the device reads A2B10G10R10_SNORM_PACK32 as a vertex attribute (facsmap's 16-byte vertices).
    bool packedNormals() const;

    /// Per-slot vertex buffers of `vertexBytes` (device-local; storage, vertex and transfer usage, so facsmap can
    /// write them), the index buffer, the pipeline for `view.vertexStride`.
    void createMesh(VkDeviceSize vertexBytes, const MeshView& view);
    VkBuffer vertexBuffer(std::uint32_t slot) const { return slots_.at(slot).vertices.buffer; }
    VkDeviceSize vertexBytes() const { return vertexBytes_; }

    /// A command buffer for the host's setup work (here: facsmap's uploads, recorded into it), begun.
    VkCommandBuffer beginSetup();
    /// Ends, submits and waits for the setup command buffer (one host submit).
    void submitSetup();

    /// Waits for the slot's previous frame (its fence), then begins its command buffer with the host's own
    /// start-of-frame barrier: the previous frame's reads of the slot's vertex buffer (vertex input, copy) before
    /// anything writes it again.
    VkCommandBuffer beginFrame(std::uint32_t slot);
    /// Records the draw and the readbacks after what facsmap recorded, ends the command buffer and submits it (the
    /// frame's one submit).
    void drawAndSubmit(std::uint32_t slot);
    /// Waits for the slot's frame; then imagePixels / vertexReadback hold it.
    void waitSlot(std::uint32_t slot);
    std::span<const std::uint8_t> imagePixels(std::uint32_t slot) const;
    std::span<const std::byte> vertexReadback(std::uint32_t slot) const;

    std::uint32_t width() const { return options_.width; }
    std::uint32_t height() const { return options_.height; }
    int validationMessages() const { return validationMessages_.load(); }
    std::string lastValidationMessage() const { return lastMessage_; }
    int hostSubmits() const { return hostSubmits_; }

  private:
    struct Buffer {
        VkBuffer buffer = VK_NULL_HANDLE;
        VkDeviceMemory memory = VK_NULL_HANDLE;
        void* mapped = nullptr;
    };
    struct Image {
        VkImage image = VK_NULL_HANDLE;
        VkDeviceMemory memory = VK_NULL_HANDLE;
        VkImageView view = VK_NULL_HANDLE;
    };
    struct Slot {
        Buffer vertices, vertexReadback, imageReadback;
        Image colour, depth;
        VkFramebuffer framebuffer = VK_NULL_HANDLE;
        VkCommandBuffer cmd = VK_NULL_HANDLE;
        VkFence fence = VK_NULL_HANDLE;
    };

    void createInstance();
    void createDevice();
    void createRenderPass();
    void createPipeline(std::uint32_t stride);
    Buffer makeBuffer(VkDeviceSize bytes, VkBufferUsageFlags usage, VkMemoryPropertyFlags properties);
    Image makeImage(VkFormat format, VkImageUsageFlags usage, VkImageAspectFlags aspect);
    std::uint32_t memoryType(std::uint32_t bits, VkMemoryPropertyFlags properties) const;
    VkDeviceMemory allocate(const VkMemoryRequirements& requirements, VkMemoryPropertyFlags properties);
    void destroy(Buffer& buffer);
    void destroy(Image& image);

    static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                    VkDebugUtilsMessageTypeFlagsEXT types,
                                                    const VkDebugUtilsMessengerCallbackDataEXT* data, void* self);

    HostOptions options_;
    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    VkPhysicalDevice physical_ = VK_NULL_HANDLE;
    VkPhysicalDeviceMemoryProperties memory_{};
    VkDevice device_ = VK_NULL_HANDLE;
    std::uint32_t family_ = 0;
    VkQueue queue_ = VK_NULL_HANDLE;
    VkCommandPool pool_ = VK_NULL_HANDLE;
    VkRenderPass renderPass_ = VK_NULL_HANDLE;
    VkPipelineLayout layout_ = VK_NULL_HANDLE;
    VkPipeline pipeline_ = VK_NULL_HANDLE;
    VkCommandBuffer setup_ = VK_NULL_HANDLE;
    Buffer indices_;
    std::uint32_t indexCount_ = 0;
    VkDeviceSize vertexBytes_ = 0;
    std::vector<std::array<float, 8>> push_; // per face: centre (vec4), scale (vec4: scale, aspect, offset x, y)
    std::vector<VkDeviceSize> faceOffsets_;
    std::vector<Slot> slots_;
    std::atomic<int> validationMessages_{0};
    std::string lastMessage_;
    int hostSubmits_ = 0;
};

} // namespace embed
