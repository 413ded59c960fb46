#pragma once
/// @file
/// DenseMorphBlend: the naive dense morph-target rig the Player is measured against. Every AU is stored on every
/// dense vertex as a position delta AND a normal delta (24 bytes per vertex per AU); a frame blends all of them:
///   p = p_rest + sum_k w_k dP_k,   n = n_rest + sum_k w_k dN_k   (normals left unnormalised, as a vertex shader
///   would normalise them). Built from BlendKernels over pieces of at most 1 GiB of deltas each (a single Vulkan
///   allocation may be limited to 2 GiB: lavapipe's maxMemoryAllocationSize), positions and normals of a piece as
///   one 2 x count "vertex" blend.

#include "facsmap/baselines/blend.hpp"
#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/gpu_timer.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

namespace facsmap {

class DenseMorphBlend {
  public:
    /// Fills one piece: `base` gets 6 * count floats (count positions, then count normals), `deltas` gets
    /// aus * 6 * count floats (per AU: count position deltas, then count normal deltas).
    using PieceFiller = std::function<void(std::uint32_t firstVertex, std::uint32_t count, std::vector<float>& base,
                                           std::vector<float>& deltas)>;

    /// @throws InvalidInput when vertices or aus is 0; VulkanError when the device cannot allocate the deltas.
    DenseMorphBlend(const Context& context, std::uint32_t vertices, std::uint32_t aus,
                    std::size_t maxPieceBytes = std::size_t{1} << 30);

    /// Uploads every piece's data, asking `fill` for it piece by piece (so the host never holds all of it).
    /// @throws InvalidInput on wrong sizes from `fill`; VulkanError.
    void setData(const PieceFiller& fill);

    /// Records, submits and waits for one frame of all pieces; returns GPU milliseconds (timestamps).
    /// @throws InvalidInput unless weights.size() == aus; VulkanError.
    double run(std::span<const float> weights);
    /// Positions (3 per vertex) and unnormalised normals of the last run.
    /// @throws VulkanError.
    void result(std::vector<float>& positions, std::vector<float>& normals) const;

    /// Bytes a frame reads and writes.
    double bytesPerFrame() const;
    /// Bytes of the stored rig: rest positions and normals plus every delta.
    double rigBytes() const;
    std::uint32_t pieceCount() const { return static_cast<std::uint32_t>(pieces_.size()); }

  private:
    struct Piece {
        std::uint32_t firstVertex;
        std::uint32_t count;
        std::unique_ptr<BlendKernel> blend;
    };
    const Context* context_;
    std::uint32_t vertices_;
    std::uint32_t aus_;
    std::vector<Piece> pieces_;
    CommandRunner runner_;
    GpuTimer timer_;
};

} // namespace facsmap
