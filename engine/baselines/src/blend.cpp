#include "facsmap/baselines/blend.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <facsmap/shaders/blend_comp.h>

#include <algorithm>

namespace facsmap {
namespace {

constexpr vk::DeviceSize kVertexBytes = 3 * sizeof(float);

uint32_t roundUp(uint32_t value, uint32_t multiple) { return (value + multiple - 1) / multiple * multiple; }

} // namespace

BlendKernel::Layout BlendKernel::plan(const Context& context, uint32_t vertexCount, uint32_t setCount,
                                      const BlendOptions& options) {
    if (vertexCount == 0 || setCount == 0) {
        throw InvalidInput("BlendKernel: " + std::to_string(vertexCount) + " vertices x " + std::to_string(setCount) +
                           " sets; both must be positive");
    }
    if (setCount > 16384) {
        throw InvalidInput("BlendKernel: " + std::to_string(setCount) + " sets; at most 16384 weights per update");
    }
    vk::DeviceSize maxBinding = context.maxStorageBufferRange();
    if (options.maxBindingBytes > 0) {
        maxBinding = std::min(maxBinding, options.maxBindingBytes);
    }
    if (options.workgroupSize == 0) {
        throw InvalidInput("BlendKernel: workgroup size 0");
    }
    // Chunk sizes in vertices are multiples of `granule`: whole blocks (4 * workgroupSize vertices are
    // 3 * workgroupSize vec4s) whose byte size is a multiple of minStorageBufferOffsetAlignment (a power of
    // two <= 256: 4 * 12 * 64 bytes are), so every chunk's offset is aligned.
    const auto alignment = static_cast<uint32_t>(context.limits().minStorageBufferOffsetAlignment);
    const uint32_t granule = std::max<uint32_t>(4 * options.workgroupSize, alignment / 4);
    const vk::DeviceSize bytesPerVertexOfChunk = kVertexBytes * setCount; // the displacement binding dominates
    const vk::DeviceSize fit = maxBinding / bytesPerVertexOfChunk / granule * granule;
    if (fit == 0) {
        throw VulkanError("BlendKernel: " + std::to_string(setCount) + " sets of " + std::to_string(granule) +
                          " vertices exceed one binding of " + std::to_string(maxBinding) + " bytes on " +
                          context.deviceName());
    }
    Layout layout;
    layout.blockVec4 = options.workgroupSize;
    layout.chunkVertices = static_cast<uint32_t>(std::min<vk::DeviceSize>(fit, roundUp(vertexCount, 4)));
    for (uint32_t first = 0; first < vertexCount; first += layout.chunkVertices) {
        Chunk chunk;
        chunk.firstVertex = first;
        chunk.vertices = std::min(layout.chunkVertices, vertexCount - first);
        chunk.paddedVertices = roundUp(chunk.vertices, 4);
        chunk.blocks = (chunk.paddedVertices * 3 / 4 + layout.blockVec4 - 1) / layout.blockVec4;
        chunk.displacementOffset = layout.displacementBytes;
        chunk.displacementBytes = vk::DeviceSize{16} * layout.blockVec4 * setCount * chunk.blocks;
        if (chunk.displacementBytes > maxBinding) {
            throw VulkanError("BlendKernel: a chunk of " + std::to_string(chunk.vertices) + " vertices x " +
                              std::to_string(setCount) + " sets exceeds one binding of " + std::to_string(maxBinding) +
                              " bytes on " + context.deviceName());
        }
        layout.displacementBytes += chunk.displacementBytes;
        layout.positionBytes += kVertexBytes * chunk.paddedVertices;
        layout.chunks.push_back(chunk);
    }
    return layout;
}

BlendKernel::BlendKernel(const Context& context, uint32_t vertexCount, uint32_t setCount, const BlendOptions& options)
    : context_(&context), vertexCount_(vertexCount), setCount_(setCount),
      layout_(plan(context, vertexCount, setCount, options)), base_(context, layout_.positionBytes),
      displacements_(context, layout_.displacementBytes), weights_(context, sizeof(float) * setCount),
      output_(context, layout_.positionBytes),
      pipeline_(context, blend_comp,
                ComputePipelineDesc{.storageBuffers = 4,
                                    .localSizeX = options.workgroupSize,
                                    .maxDescriptorSets = static_cast<uint32_t>(layout_.chunks.size())}),
      runner_(context), timer_(context) {
    // Padding lanes compute on zeros, never on uninitialised memory.
    base_.fill(0);
    displacements_.fill(0);
    weights_.fill(0);
    for (const Chunk& chunk : layout_.chunks) {
        const vk::DeviceSize positionOffset = kVertexBytes * chunk.firstVertex;
        const vk::DeviceSize positionBytes = kVertexBytes * chunk.paddedVertices;
        const BufferRange ranges[] = {
            base_.range(positionOffset, positionBytes),
            displacements_.range(chunk.displacementOffset, chunk.displacementBytes),
            weights_.range(0, weights_.size()),
            output_.range(positionOffset, positionBytes),
        };
        sets_.push_back(pipeline_.allocateSet());
        pipeline_.updateSet(*sets_.back(), ranges);
    }
}

void BlendKernel::setBase(std::span<const float> positions) {
    if (positions.size() != std::size_t{3} * vertexCount_) {
        throw InvalidInput("BlendKernel::setBase: " + std::to_string(positions.size()) + " floats for " +
                           std::to_string(vertexCount_) + " vertices (want 3 per vertex)");
    }
    // Chunks are contiguous in the position buffers: one write.
    base_.write(0, std::as_bytes(positions));
}

void BlendKernel::setDisplacements(std::span<const float> displacements) {
    const std::size_t perSet = std::size_t{3} * vertexCount_;
    if (displacements.size() != perSet * setCount_) {
        throw InvalidInput("BlendKernel::setDisplacements: " + std::to_string(displacements.size()) + " floats for " +
                           std::to_string(setCount_) + " sets of " + std::to_string(vertexCount_) +
                           " vertices (want 3 per vertex per set)");
    }
    // Block b of set k in a chunk holds the chunk's floats [4 B b, 4 B (b + 1)) of set k (B = blockVec4);
    // a block may start inside a vertex, which the flat float view does not care about.
    StagingUploader uploader(*context_);
    const std::size_t blockFloats = std::size_t{4} * layout_.blockVec4;
    for (const Chunk& chunk : layout_.chunks) {
        const std::size_t chunkFloats = std::size_t{3} * chunk.vertices;
        for (uint32_t b = 0; b < chunk.blocks; ++b) {
            const std::size_t first = blockFloats * b;
            if (first >= chunkFloats) {
                break; // padding blocks stay zero
            }
            const std::size_t n = std::min(blockFloats, chunkFloats - first);
            for (uint32_t k = 0; k < setCount_; ++k) {
                const std::span<const float> part =
                    displacements.subspan(perSet * k + std::size_t{3} * chunk.firstVertex + first, n);
                const vk::DeviceSize at = chunk.displacementOffset +
                                          vk::DeviceSize{16} * layout_.blockVec4 * (std::size_t{setCount_} * b + k);
                uploader.write(displacements_, at, std::as_bytes(part));
            }
        }
    }
    uploader.flush();
}

void BlendKernel::record(vk::CommandBuffer cmd, std::span<const float> weights) const {
    if (weights.size() != setCount_) {
        throw InvalidInput("BlendKernel: " + std::to_string(weights.size()) + " weights for " +
                           std::to_string(setCount_) + " sets");
    }
    // The previous blend on this queue may still read the weights this update overwrites.
    computeToTransferBarrier(cmd);
    cmd.updateBuffer(weights_.handle(), 0, weights.size_bytes(), weights.data());
    transferToComputeBarrier(cmd);
    pipeline_.bind(cmd);
    for (std::size_t c = 0; c < layout_.chunks.size(); ++c) {
        const Chunk& chunk = layout_.chunks[c];
        const BlendPush push{chunk.paddedVertices * 3 / 4, setCount_};
        pipeline_.bindSet(cmd, *sets_[c]);
        pipeline_.push(cmd, push);
        pipeline_.dispatchInvocations(cmd, push.vec4Count);
    }
}

double BlendKernel::run(std::span<const float> weights) {
    if (weights.size() != setCount_) {
        throw InvalidInput("BlendKernel::run: " + std::to_string(weights.size()) + " weights for " +
                           std::to_string(setCount_) + " sets");
    }
    translateVkErrors("running the blend kernel", [&] {
        const vk::CommandBuffer cmd = runner_.begin();
        timer_.reset(cmd);
        // The weight update is timed too: it is part of every frame.
        timer_.start(cmd);
        record(cmd, weights);
        timer_.stop(cmd);
        runner_.submitAndWait();
    });
    return timer_.milliseconds();
}

std::vector<float> BlendKernel::result() const {
    std::vector<float> positions(std::size_t{3} * vertexCount_);
    output_.read(0, std::as_writable_bytes(std::span<float>(positions)));
    return positions;
}

double BlendKernel::bytesPerBlend() const {
    return static_cast<double>(kVertexBytes) * vertexCount_ * (setCount_ + 2.0) + sizeof(float) * setCount_;
}

} // namespace facsmap
