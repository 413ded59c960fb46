#pragma once
/// @file
/// Device buffers: DeviceBuffer (bytes, storage + transfer usage) and its typed view Buffer<T>, filled and read
/// back through host-visible staging buffers of bounded size, so buffers larger than any one staging chunk (or than
/// maxStorageBufferRange) move in pieces.

#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/device_memory.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <type_traits>
#include <vector>

namespace facsmap {

/// A range of a buffer as a descriptor binds it.
struct BufferRange {
    vk::Buffer buffer;
    vk::DeviceSize offset = 0;
    vk::DeviceSize size = 0;
};

/// Where a buffer's memory lives.
enum class MemoryPlacement {
    DeviceLocal, ///< for kernels; filled through staging
    HostStaging, ///< host-visible and coherent, mapped for its whole life (staging and readback)
};

/// Default size of one staging chunk.
inline constexpr vk::DeviceSize kDefaultStagingBytes = vk::DeviceSize{32} << 20;

/// An untyped buffer with its own memory allocation, usable as storage buffer and transfer source/destination.
/// Thread safety: as its Context (uploads and downloads submit to the Context's queue).
class DeviceBuffer {
  public:
    /// @throws InvalidInput when `bytes` is 0; VulkanError when the buffer or its memory cannot be created
    ///         (for example more than maxMemoryAllocationSize).
    DeviceBuffer(const Context& context, vk::DeviceSize bytes, MemoryPlacement placement = MemoryPlacement::DeviceLocal,
                 vk::BufferUsageFlags extraUsage = {});

    vk::Buffer handle() const { return *buffer_; }
    vk::DeviceSize size() const { return size_; }
    const Context& context() const { return *context_; }
    MemoryPlacement placement() const { return placement_; }

    /// The whole or part of the buffer, for a descriptor.
    /// @throws InvalidInput when [offset, offset + bytes) is not inside the buffer.
    BufferRange range(vk::DeviceSize offset, vk::DeviceSize bytes) const;

    /// Copies `bytes` to [offset, offset + bytes.size()) through staging and waits for the copy.
    /// @throws InvalidInput on a range outside the buffer; VulkanError on a failed Vulkan call.
    void write(vk::DeviceSize offset, std::span<const std::byte> bytes,
               vk::DeviceSize stagingBytes = kDefaultStagingBytes) const;
    /// Copies [offset, offset + out.size()) into `out` through staging.
    /// @throws InvalidInput on a range outside the buffer; VulkanError on a failed Vulkan call.
    void read(vk::DeviceSize offset, std::span<std::byte> out,
              vk::DeviceSize stagingBytes = kDefaultStagingBytes) const;
    /// Sets every 32-bit word of the buffer to `word` (vkCmdFillBuffer) and waits.
    /// @throws VulkanError on a failed Vulkan call.
    void fill(uint32_t word) const;

    /// Host pointer of a HostStaging buffer (persistently mapped); nullptr for DeviceLocal.
    std::byte* mapped() const { return mapped_; }

  private:
    void checkRange(vk::DeviceSize offset, vk::DeviceSize bytes, const char* what) const;

    const Context* context_;
    vk::DeviceSize size_;
    MemoryPlacement placement_;
    vk::raii::Buffer buffer_{nullptr};
    std::optional<DeviceMemory> memory_;
    std::byte* mapped_ = nullptr;
};

/// Uploads recorded into a host's command buffer instead of submitted by facsmap (a rig asset, a player's or a
/// crowd's initial outputs): the copies go into `commandBuffer()` (in the recording state, from a pool of the
/// Context's queue family, outside a render pass), each batch followed by a transfer -> all-commands barrier, and
/// the staging memory they read is kept here. Keep this object until the host's submission of that command buffer
/// has finished on the device, then destroy it; submit the command buffer before any frame that reads what it
/// uploads.
/// Thread safety: as its Context.
class RecordedUploads {
  public:
    RecordedUploads(const Context& context, vk::CommandBuffer commandBuffer)
        : context_(&context), commandBuffer_(commandBuffer) {}
    RecordedUploads(const RecordedUploads&) = delete;
    RecordedUploads& operator=(const RecordedUploads&) = delete;

    const Context& context() const { return *context_; }
    vk::CommandBuffer commandBuffer() const { return commandBuffer_; }
    /// Keeps a staging buffer the recorded copies read.
    void keep(std::unique_ptr<DeviceBuffer> staging) { staging_.push_back(std::move(staging)); }
    /// Bytes of staging held.
    vk::DeviceSize stagingBytes() const;

  private:
    const Context* context_;
    vk::CommandBuffer commandBuffer_;
    std::vector<std::unique_ptr<DeviceBuffer>> staging_;
};

/// Many writes into device buffers gathered into staging chunks: one copy submission per full chunk instead of
/// one per write, and writes that continue the previous one in the same buffer merge into one copy region.
/// Nothing reaches the device before flush() (or a chunk filling up). With RecordedUploads, flush() records the
/// copies into its command buffer and hands the staging chunk to it instead of submitting and waiting.
class StagingUploader {
  public:
    /// @throws VulkanError when the staging buffer cannot be created.
    explicit StagingUploader(const Context& context, vk::DeviceSize stagingBytes = kDefaultStagingBytes);
    /// Records instead of submitting (see RecordedUploads).
    /// @throws VulkanError when the staging buffer cannot be created.
    explicit StagingUploader(RecordedUploads& recorded, vk::DeviceSize stagingBytes = kDefaultStagingBytes);

    /// Queues a copy of `bytes` to `destination` at `offset` (split over chunks when larger than one).
    /// @throws InvalidInput on a range outside `destination`; VulkanError on a failed Vulkan call.
    void write(const DeviceBuffer& destination, vk::DeviceSize offset, std::span<const std::byte> bytes);
    /// Submits the pending copies and waits for them.
    /// @throws VulkanError on a failed Vulkan call.
    void flush();

  private:
    struct Pending {
        vk::Buffer destination;
        vk::BufferCopy region;
    };
    void recordCopies(vk::CommandBuffer cmd) const;

    const Context* context_;
    RecordedUploads* recorded_ = nullptr;
    vk::DeviceSize stagingBytes_;
    std::unique_ptr<DeviceBuffer> staging_;
    vk::DeviceSize used_ = 0;
    std::vector<Pending> pending_;
};

/// A DeviceBuffer holding `count` values of T (trivially copyable, as the shader sees them: mind std430).
template <class T> class Buffer {
    static_assert(std::is_trivially_copyable_v<T>, "Buffer<T> copies T bytewise");

  public:
    /// @throws InvalidInput when count is 0; VulkanError as DeviceBuffer.
    Buffer(const Context& context, std::size_t count, MemoryPlacement placement = MemoryPlacement::DeviceLocal)
        : count_(count), buffer_(context, vk::DeviceSize{sizeof(T)} * count, placement) {}

    /// Writes `values` starting at element `first`.
    /// @throws InvalidInput when they do not fit; VulkanError on a failed Vulkan call.
    void upload(std::span<const T> values, std::size_t first = 0) {
        buffer_.write(vk::DeviceSize{sizeof(T)} * first, std::as_bytes(values));
    }
    /// Reads all elements back.
    /// @throws VulkanError on a failed Vulkan call.
    std::vector<T> download() const { return download(0, count_); }
    /// Reads `n` elements from element `first`.
    /// @throws InvalidInput on a range outside the buffer; VulkanError on a failed Vulkan call.
    std::vector<T> download(std::size_t first, std::size_t n) const {
        std::vector<T> values(n);
        buffer_.read(vk::DeviceSize{sizeof(T)} * first, std::as_writable_bytes(std::span<T>(values)));
        return values;
    }

    std::size_t count() const { return count_; }
    const DeviceBuffer& raw() const { return buffer_; }
    vk::Buffer handle() const { return buffer_.handle(); }
    /// Elements [first, first + n) for a descriptor.
    /// @throws InvalidInput on a range outside the buffer.
    BufferRange range(std::size_t first, std::size_t n) const {
        return buffer_.range(vk::DeviceSize{sizeof(T)} * first, vk::DeviceSize{sizeof(T)} * n);
    }

  private:
    std::size_t count_;
    DeviceBuffer buffer_;
};

} // namespace facsmap
