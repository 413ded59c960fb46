#include "facsmap/gpu/compute_pipeline.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <vector>

namespace facsmap {

ComputePipelineBase::ComputePipelineBase(const Context& context, std::span<const uint32_t> spirv,
                                         const ComputePipelineDesc& desc)
    : context_(&context), desc_(desc) {
    if (spirv.empty()) {
        throw InvalidInput("ComputePipeline: empty SPIR-V");
    }
    if (desc.storageBuffers == 0 && !desc.uniformBuffer) {
        throw InvalidInput("ComputePipeline: a compute kernel needs at least one buffer binding");
    }
    if (desc.pushConstantBytes % 4 != 0) {
        throw InvalidInput("ComputePipeline: push constants of " + std::to_string(desc.pushConstantBytes) +
                           " bytes are not a multiple of 4");
    }
    if (desc.localSizeX == 0) {
        throw InvalidInput("ComputePipeline: local size 0");
    }
    const vk::PhysicalDeviceLimits& limits = context.limits();
    if (desc.pushConstantBytes > limits.maxPushConstantsSize) {
        throw VulkanError("ComputePipeline: push constants of " + std::to_string(desc.pushConstantBytes) +
                          " bytes exceed maxPushConstantsSize = " + std::to_string(limits.maxPushConstantsSize) +
                          " of " + context.deviceName() + " (move the data into a buffer)");
    }
    if (desc.localSizeX > limits.maxComputeWorkGroupSize[0] ||
        desc.localSizeX > limits.maxComputeWorkGroupInvocations) {
        throw VulkanError("ComputePipeline: workgroup size " + std::to_string(desc.localSizeX) +
                          " exceeds the limits of " + context.deviceName());
    }
    if (desc.storageBuffers > limits.maxPerStageDescriptorStorageBuffers) {
        throw VulkanError("ComputePipeline: " + std::to_string(desc.storageBuffers) +
                          " storage buffers exceed maxPerStageDescriptorStorageBuffers = " +
                          std::to_string(limits.maxPerStageDescriptorStorageBuffers));
    }

    translateVkErrors("creating a compute pipeline", [&] {
        const vk::raii::Device& device = context.device();
        std::vector<vk::DescriptorSetLayoutBinding> bindings;
        for (uint32_t i = 0; i < desc.storageBuffers; ++i) {
            bindings.emplace_back(i, vk::DescriptorType::eStorageBuffer, 1, vk::ShaderStageFlagBits::eCompute);
        }
        if (desc.uniformBuffer) {
            bindings.emplace_back(desc.storageBuffers, vk::DescriptorType::eUniformBuffer, 1,
                                  vk::ShaderStageFlagBits::eCompute);
        }
        const uint32_t firstTexel = desc.storageBuffers + (desc.uniformBuffer ? 1u : 0u);
        for (uint32_t i = 0; i < desc.uniformTexelBuffers; ++i) {
            bindings.emplace_back(firstTexel + i, vk::DescriptorType::eUniformTexelBuffer, 1,
                                  vk::ShaderStageFlagBits::eCompute);
        }
        setLayout_ =
            vk::raii::DescriptorSetLayout(device, vk::DescriptorSetLayoutCreateInfo({}, bindings), context.allocator());

        const vk::PushConstantRange pushRange(vk::ShaderStageFlagBits::eCompute, 0, desc.pushConstantBytes);
        const vk::DescriptorSetLayout setLayout = *setLayout_;
        vk::PipelineLayoutCreateInfo layoutInfo({}, setLayout);
        if (desc.pushConstantBytes > 0) {
            layoutInfo.setPushConstantRanges(pushRange);
        }
        layout_ = vk::raii::PipelineLayout(device, layoutInfo, context.allocator());

        const vk::raii::ShaderModule module(device, vk::ShaderModuleCreateInfo({}, spirv.size_bytes(), spirv.data()),
                                            context.allocator());
        std::vector<uint32_t> values{desc_.localSizeX};
        values.insert(values.end(), desc_.constants.begin(), desc_.constants.end());
        std::vector<vk::SpecializationMapEntry> entries;
        for (uint32_t k = 0; k < values.size(); ++k) {
            entries.emplace_back(k, static_cast<uint32_t>(sizeof(uint32_t) * k), sizeof(uint32_t));
        }
        const vk::SpecializationInfo specialization(static_cast<uint32_t>(entries.size()), entries.data(),
                                                    sizeof(uint32_t) * values.size(), values.data());
        const vk::PipelineShaderStageCreateInfo stage({}, vk::ShaderStageFlagBits::eCompute, *module, "main",
                                                      &specialization);
        pipeline_ = vk::raii::Pipeline(device, context.pipelineCache(),
                                       vk::ComputePipelineCreateInfo({}, stage, *layout_), context.allocator());

        std::vector<vk::DescriptorPoolSize> sizes;
        if (desc.storageBuffers > 0) {
            sizes.emplace_back(vk::DescriptorType::eStorageBuffer, desc.storageBuffers * desc.maxDescriptorSets);
        }
        if (desc.uniformBuffer) {
            sizes.emplace_back(vk::DescriptorType::eUniformBuffer, desc.maxDescriptorSets);
        }
        if (desc.uniformTexelBuffers > 0) {
            sizes.emplace_back(vk::DescriptorType::eUniformTexelBuffer,
                               desc.uniformTexelBuffers * desc.maxDescriptorSets);
        }
        pool_ =
            vk::raii::DescriptorPool(device,
                                     vk::DescriptorPoolCreateInfo(vk::DescriptorPoolCreateFlagBits::eFreeDescriptorSet,
                                                                  desc.maxDescriptorSets, sizes),
                                     context.allocator());
    });
}

vk::raii::DescriptorSet ComputePipelineBase::allocateSet() const {
    return translateVkErrors("allocating a descriptor set", [&] {
        const vk::DescriptorSetLayout layout = *setLayout_;
        vk::raii::DescriptorSets sets(context_->device(), vk::DescriptorSetAllocateInfo(*pool_, layout));
        return std::move(sets.front());
    });
}

void ComputePipelineBase::updateSet(vk::DescriptorSet set, std::span<const BufferRange> storage,
                                    std::optional<BufferRange> uniform) const {
    if (storage.size() != desc_.storageBuffers || uniform.has_value() != desc_.uniformBuffer) {
        throw InvalidInput("ComputePipeline::updateSet: " + std::to_string(storage.size()) + " storage ranges" +
                           (uniform ? " and a uniform" : "") + " for a layout of " +
                           std::to_string(desc_.storageBuffers) + (desc_.uniformBuffer ? " and a uniform" : ""));
    }
    const vk::PhysicalDeviceLimits& limits = context_->limits();
    std::vector<vk::DescriptorBufferInfo> infos;
    for (std::size_t i = 0; i < storage.size(); ++i) {
        const BufferRange& r = storage[i];
        if (r.size == 0 || r.size > limits.maxStorageBufferRange) {
            throw InvalidInput("ComputePipeline::updateSet: binding " + std::to_string(i) + " of " +
                               std::to_string(r.size) + " bytes; the device binds 1 .. maxStorageBufferRange = " +
                               std::to_string(limits.maxStorageBufferRange));
        }
        if (r.offset % limits.minStorageBufferOffsetAlignment != 0) {
            throw InvalidInput("ComputePipeline::updateSet: binding " + std::to_string(i) + " at offset " +
                               std::to_string(r.offset) + ", not a multiple of minStorageBufferOffsetAlignment = " +
                               std::to_string(limits.minStorageBufferOffsetAlignment));
        }
        infos.emplace_back(r.buffer, r.offset, r.size);
    }
    if (uniform) {
        if (uniform->size == 0 || uniform->size > limits.maxUniformBufferRange ||
            uniform->offset % limits.minUniformBufferOffsetAlignment != 0) {
            throw InvalidInput("ComputePipeline::updateSet: uniform range of " + std::to_string(uniform->size) +
                               " bytes at offset " + std::to_string(uniform->offset) + " breaks the device's limits");
        }
        infos.emplace_back(uniform->buffer, uniform->offset, uniform->size);
    }
    std::vector<vk::WriteDescriptorSet> writes;
    for (uint32_t i = 0; i < infos.size(); ++i) {
        const vk::DescriptorType type =
            i < desc_.storageBuffers ? vk::DescriptorType::eStorageBuffer : vk::DescriptorType::eUniformBuffer;
        writes.emplace_back(set, i, 0, 1, type, nullptr, &infos[i]);
    }
    context_->device().updateDescriptorSets(writes, {});
}

void ComputePipelineBase::updateTexelBuffers(vk::DescriptorSet set, std::span<const vk::BufferView> views) const {
    if (views.size() != desc_.uniformTexelBuffers) {
        throw InvalidInput("ComputePipeline::updateTexelBuffers: " + std::to_string(views.size()) +
                           " views for a layout of " + std::to_string(desc_.uniformTexelBuffers));
    }
    const uint32_t firstTexel = desc_.storageBuffers + (desc_.uniformBuffer ? 1u : 0u);
    std::vector<vk::WriteDescriptorSet> writes;
    for (uint32_t i = 0; i < views.size(); ++i) {
        writes.emplace_back(set, firstTexel + i, 0, 1, vk::DescriptorType::eUniformTexelBuffer, nullptr, nullptr,
                            &views[i]);
    }
    context_->device().updateDescriptorSets(writes, {});
}

void ComputePipelineBase::bind(vk::CommandBuffer cmd) const {
    cmd.bindPipeline(vk::PipelineBindPoint::eCompute, *pipeline_);
}

void ComputePipelineBase::bindSet(vk::CommandBuffer cmd, vk::DescriptorSet set) const {
    cmd.bindDescriptorSets(vk::PipelineBindPoint::eCompute, *layout_, 0, set, {});
}

GroupGrid ComputePipelineBase::gridFor(uint64_t groups) const {
    const auto& maxCount = context_->limits().maxComputeWorkGroupCount;
    if (groups == 0) {
        return GroupGrid{0, 0};
    }
    const uint64_t x = std::min<uint64_t>(groups, maxCount[0]);
    const uint64_t y = (groups + x - 1) / x;
    if (y > maxCount[1]) {
        throw VulkanError("ComputePipeline: " + std::to_string(groups) + " workgroups exceed a " +
                          std::to_string(maxCount[0]) + " x " + std::to_string(maxCount[1]) + " grid");
    }
    return GroupGrid{static_cast<uint32_t>(x), static_cast<uint32_t>(y)};
}

void ComputePipelineBase::dispatchInvocations(vk::CommandBuffer cmd, uint64_t invocations) const {
    const GroupGrid grid = gridFor((invocations + desc_.localSizeX - 1) / desc_.localSizeX);
    if (grid.x > 0) {
        cmd.dispatch(grid.x, grid.y, 1);
    }
}

void ComputePipelineBase::pushBytes(vk::CommandBuffer cmd, const void* data, uint32_t size) const {
    cmd.pushConstants(*layout_, vk::ShaderStageFlagBits::eCompute, 0, size, data);
}

} // namespace facsmap
