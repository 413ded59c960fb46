#include "compute_raster.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/gpu/command.hpp"

#include <facsmap/shaders/raster_points_comp.h>
#include <facsmap/shaders/raster_resolve_points_comp.h>
#include <facsmap/shaders/raster_resolve_triangles_comp.h>
#include <facsmap/shaders/raster_triangles_comp.h>

#include <algorithm>
#include <array>
#include <string>

namespace facsmap {
namespace {

static_assert(FACSMAP_SPEC_RASTER_COMPACT == 1, "ComputePipelineDesc::constants begin at constant 1");

ComputePipelineDesc rasterDesc(const ComputeRasterSetup& setup) {
    return ComputePipelineDesc{.storageBuffers = 4,
                               .uniformBuffer = true,
                               .uniformTexelBuffers = 1,
                               .localSizeX = 256,
                               .maxDescriptorSets = setup.slots,
                               .constants = {setup.compactBox ? 1u : 0u}};
}

std::span<const std::uint32_t> rasterShader(bool triangles) {
    if (triangles) return raster_triangles_comp;
    return raster_points_comp;
}

std::span<const std::uint32_t> resolveShader(bool triangles) {
    if (triangles) return raster_resolve_triangles_comp;
    return raster_resolve_points_comp;
}

} // namespace

std::uint64_t ComputeRaster::maxPixels(const Context& context) {
    return std::min<std::uint64_t>(context.maxStorageBufferRange() / 8, context.limits().maxTexelBufferElements);
}

std::string ComputeRaster::unsupported(const Context& context, std::uint32_t width, std::uint32_t height) {
    const std::uint64_t pixels = std::uint64_t{width} * height;
    if (context.int64Atomics() && pixels <= maxPixels(context)) {
        return {};
    }
    return "the compute rasteriser needs 64-bit buffer atomics (" + context.deviceName() +
           (context.int64Atomics() ? " has them" : " was not created with them") + ") and at most " +
           std::to_string(maxPixels(context)) + " pixels (" + std::to_string(pixels) + " asked for)";
}

// Before the pipelines are made: their shaders declare Int64Atomics, which a device without the feature must not see.
const ComputeRasterSetup& ComputeRaster::checked(const Context& context, const ComputeRasterSetup& setup) {
    if (const std::string reason = unsupported(context, setup.width, setup.height); !reason.empty()) {
        throw VulkanError(reason);
    }
    return setup;
}

ComputeRaster::ComputeRaster(const Context& context, const ComputeRasterSetup& setup)
    : context_(&context), setup_(checked(context, setup)),
      raster_(context, rasterShader(setup.indices != nullptr), rasterDesc(setup)),
      resolve_(context, resolveShader(setup.indices != nullptr), rasterDesc(setup)) {
    const std::uint64_t pixels = std::uint64_t{setup.width} * setup.height;
    const PositionBox box = setup.compactBox.value_or(PositionBox{});
    const RasterParams params{glm::vec4(setup.albedo[0], setup.albedo[1], setup.albedo[2], 1.0f),
                              glm::vec4(box.origin[0], box.origin[1], box.origin[2], 0.0f),
                              glm::vec4(box.step(0), box.step(1), box.step(2), 0.0f),
                              setup.background,
                              setup.cullBackfacing ? 1u : 0u,
                              setup.maxRadius};
    params_ = std::make_unique<DeviceBuffer>(context, sizeof params, MemoryPlacement::DeviceLocal,
                                             vk::BufferUsageFlagBits::eUniformBuffer);
    params_->write(0, std::as_bytes(std::span<const RasterParams>(&params, 1)));
    for (std::uint32_t s = 0; s < setup.slots; ++s) {
        Slot slot;
        slot.visibility = std::make_unique<DeviceBuffer>(context, pixels * 8, MemoryPlacement::DeviceLocal,
                                                         vk::BufferUsageFlagBits::eUniformTexelBuffer);
        slot.texels = vk::raii::BufferView(
            context.device(),
            vk::BufferViewCreateInfo({}, slot.visibility->handle(), vk::Format::eR32G32Uint, 0, VK_WHOLE_SIZE),
            context.allocator());
        slot.raster = raster_.allocateSet();
        slot.resolve = resolve_.allocateSet();
        raster_.updateTexelBuffers(*slot.raster, std::array{*slot.texels});
        resolve_.updateTexelBuffers(*slot.resolve, std::array{*slot.texels});
        slots_.push_back(std::move(slot));
    }
}

void ComputeRaster::record(vk::CommandBuffer cmd, std::uint32_t slot, const BufferRange& vertices,
                           PlayerVertexFormat format, RasterPush push, const BufferRange& image) const {
    const Slot& s = slots_.at(slot);
    const DeviceBuffer& visibility = *s.visibility;
    // A point cloud has no indices: the visibility buffer stands in (never read through that binding).
    const BufferRange indices = setup_.indices != nullptr ? setup_.indices->range(0, setup_.indices->size())
                                                          : visibility.range(0, visibility.size());
    const BufferRange ranges[] = {vertices, indices, visibility.range(0, visibility.size()), image};
    const BufferRange params = params_->range(0, params_->size());
    raster_.updateSet(*s.raster, ranges, params);
    resolve_.updateSet(*s.resolve, ranges, params);

    push.primitives = setup_.primitives;
    push.floatNormals = format == PlayerVertexFormat::PositionNormalFloat ? 1u : 0u;
    push.width = setup_.width;
    push.height = setup_.height;

    cmd.fillBuffer(visibility.handle(), 0, VK_WHOLE_SIZE, FACSMAP_RASTER_EMPTY_WORD);
    transferToComputeBarrier(cmd);
    raster_.bind(cmd);
    raster_.bindSet(cmd, *s.raster);
    raster_.push(cmd, push);
    raster_.dispatchInvocations(cmd, setup_.primitives);
    computeToComputeBarrier(cmd);
    resolve_.bind(cmd);
    resolve_.bindSet(cmd, *s.resolve);
    resolve_.push(cmd, push);
    resolve_.dispatchInvocations(cmd, std::uint64_t{setup_.width} * setup_.height);
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader, vk::AccessFlagBits::eShaderWrite,
                  vk::PipelineStageFlagBits::eHost, vk::AccessFlagBits::eHostRead);
}

vk::DeviceSize ComputeRaster::deviceBytes() const {
    vk::DeviceSize bytes = params_->size();
    for (const Slot& s : slots_) bytes += s.visibility->size();
    return bytes;
}

} // namespace facsmap
