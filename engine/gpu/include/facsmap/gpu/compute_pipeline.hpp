#pragma once
/// @file
/// ComputePipeline<Push>: a compute pipeline built from SPIR-V embedded at build time, with a descriptor set layout
/// of N storage buffers (bindings 0..N-1, optionally one uniform buffer at binding N, then uniform texel buffers),
/// typed push constants,
/// the workgroup size given as specialization constant 0 (`layout(local_size_x_id = 0) in;` in the shader) and
/// optional 32-bit specialization constants 1, 2, ... after it.

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/context.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <cstdint>
#include <optional>
#include <span>
#include <type_traits>
#include <vector>

namespace facsmap {

/// What a pipeline's shader expects.
struct ComputePipelineDesc {
    uint32_t storageBuffers = 1; ///< bindings 0 .. storageBuffers-1
    bool uniformBuffer = false;  ///< one uniform buffer at binding `storageBuffers`
    /// Uniform texel buffers (GLSL samplerBuffer / usamplerBuffer) at the bindings after the buffers above.
    uint32_t uniformTexelBuffers = 0;
    uint32_t pushConstantBytes = 0;
    uint32_t localSizeX = 256; ///< specialization constant 0
    uint32_t maxDescriptorSets = 16;
    /// Specialization constants 1, 2, ... (`layout(constant_id = k) const uint/bool ...`), each 32 bits.
    std::vector<uint32_t> constants{};
};

/// A workgroup grid: x <= maxComputeWorkGroupCount[0], the shader folds (x, y) back into one index.
struct GroupGrid {
    uint32_t x = 1;
    uint32_t y = 1;
};

/// The untyped part of ComputePipeline<Push>.
class ComputePipelineBase {
  public:
    /// @throws InvalidInput on empty SPIR-V, 0 bindings, a push-constant size not a multiple of 4, or localSizeX 0;
    ///         VulkanError when pushConstantBytes > maxPushConstantsSize, localSizeX > the device's
    ///         maxComputeWorkGroupSize[0], or pipeline creation fails.
    ComputePipelineBase(const Context& context, std::span<const uint32_t> spirv, const ComputePipelineDesc& desc);

    /// A descriptor set from this pipeline's pool (freed when the returned object dies).
    /// @throws VulkanError when the pool (desc.maxDescriptorSets) is exhausted.
    vk::raii::DescriptorSet allocateSet() const;
    /// Points the storage bindings (and the uniform one) of `set` at buffer ranges.
    /// @throws InvalidInput on a wrong count, a range larger than maxStorageBufferRange (or maxUniformBufferRange),
    ///         an empty range, or an offset not a multiple of minStorageBufferOffsetAlignment.
    void updateSet(vk::DescriptorSet set, std::span<const BufferRange> storage,
                   std::optional<BufferRange> uniform = std::nullopt) const;
    /// Points the uniform texel bindings of `set` at buffer views (one per desc.uniformTexelBuffers, in order).
    /// @throws InvalidInput on a wrong count.
    void updateTexelBuffers(vk::DescriptorSet set, std::span<const vk::BufferView> views) const;

    void bind(vk::CommandBuffer cmd) const;
    void bindSet(vk::CommandBuffer cmd, vk::DescriptorSet set) const;

    /// The grid covering `groups` workgroups.
    /// @throws VulkanError when even a 2D grid of the device's maximum counts cannot hold them.
    GroupGrid gridFor(uint64_t groups) const;
    /// Dispatches enough workgroups of localSizeX for `invocations` invocations on a 2D grid.
    /// @throws VulkanError as gridFor.
    void dispatchInvocations(vk::CommandBuffer cmd, uint64_t invocations) const;

    uint32_t localSizeX() const { return desc_.localSizeX; }
    const ComputePipelineDesc& desc() const { return desc_; }
    const Context& context() const { return *context_; }
    vk::PipelineLayout layout() const { return *layout_; }

  protected:
    void pushBytes(vk::CommandBuffer cmd, const void* data, uint32_t size) const;

  private:
    const Context* context_;
    ComputePipelineDesc desc_;
    vk::raii::DescriptorSetLayout setLayout_{nullptr};
    vk::raii::PipelineLayout layout_{nullptr};
    vk::raii::Pipeline pipeline_{nullptr};
    vk::raii::DescriptorPool pool_{nullptr};
};

/// Marks a pipeline without push constants.
struct NoPushConstants {};

/// A compute pipeline whose push-constant block is the struct Push (laid out as the shader's std430 block).
template <class Push = NoPushConstants> class ComputePipeline : public ComputePipelineBase {
    static_assert(std::is_trivially_copyable_v<Push>, "push constants are copied bytewise");
    static constexpr uint32_t kPushBytes = std::is_empty_v<Push> ? 0u : static_cast<uint32_t>(sizeof(Push));
    static_assert(kPushBytes % 4 == 0, "push-constant blocks are made of 4-byte words");

  public:
    /// `desc.pushConstantBytes` is set from sizeof(Push).
    /// @throws as ComputePipelineBase (VulkanError when sizeof(Push) > maxPushConstantsSize).
    ComputePipeline(const Context& context, std::span<const uint32_t> spirv, ComputePipelineDesc desc)
        : ComputePipelineBase(context, spirv, withPush(desc)) {}

    void push(vk::CommandBuffer cmd, const Push& values) const requires(!std::is_empty_v<Push>) {
        pushBytes(cmd, &values, kPushBytes);
    }

  private:
    static ComputePipelineDesc withPush(ComputePipelineDesc desc) {
        desc.pushConstantBytes = kPushBytes;
        return desc;
    }
};

} // namespace facsmap
