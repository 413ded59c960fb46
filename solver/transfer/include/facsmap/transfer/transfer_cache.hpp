#pragma once
/// @file
/// What the transfers onto many targets can share (a batch over the identities of one template). With uniform edge
/// weights and no curvature-normal term (the defaults) the transfer's matrix depends only on the template's triangles
/// and the anchors, and the source's prepared transforms only on the source frames in template space: targets
/// conformed from one template and one source share both, so a further target costs its right-hand sides and one
/// back-substitution. The cache compares its inputs exactly (the whole matrix, every frame), never by a hash or a
/// name, so a hit is the factor a fresh build would have made and the results are the same bits (tested).

#include "facsmap/numerics/factor_cache.hpp"
#include "facsmap/transfer/deviation_transfer.hpp"

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace facsmap {

/// Keeps the last factorisation and the last prepared source (a batch has one template and one source; keeping
/// one of each bounds the memory). Not thread-safe: one cache per thread of transfers.
class TransferCache {
  public:
    struct PreparedSource {
        std::shared_ptr<const TransferSource> source;
        std::shared_ptr<const SourceTransforms> transforms;
    };
    struct Counts {
        std::size_t factorsBuilt = 0;
        std::size_t factorsShared = 0;
        std::size_t sourcesBuilt = 0;
        std::size_t sourcesShared = 0;
    };

    /// The factorisations, for DeviationTransfer's constructor.
    FactorCache& factors() noexcept { return factors_; }

    /// The source prepared for a transfer with `options` (its 1-rings and its smoothed per-shape transforms): the kept
    /// one when the neutral, triangles, frames and the options that shape them (oneRing, transformSmoothing) equal
    /// its, otherwise a new one, which is kept instead.
    /// @throws InvalidInput as TransferSource and SourceTransforms.
    PreparedSource source(const Positions& neutral, std::span<const Triangle> triangles,
                          std::span<const Positions> shapes, const DeviationTransferOptions& options);

    Counts counts() const noexcept;

  private:
    struct Source {
        Positions neutral;
        std::vector<Triangle> triangles;
        std::vector<Positions> shapes;
        OneRingOptions oneRing;
        int smoothing = 0;
        PreparedSource prepared;
    };
    FactorCache factors_;
    std::unique_ptr<Source> source_;
    std::size_t sourcesBuilt_ = 0;
    std::size_t sourcesShared_ = 0;
};

} // namespace facsmap
