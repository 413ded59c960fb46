#include "facsmap/baselines/dense_morph.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <algorithm>
#include <string>

namespace facsmap {

DenseMorphBlend::DenseMorphBlend(const Context& context, std::uint32_t vertices, std::uint32_t aus,
                                 std::size_t maxPieceBytes)
    : context_(&context), vertices_(vertices), aus_(aus), runner_(context), timer_(context) {
    if (vertices == 0 || aus == 0) {
        throw InvalidInput("DenseMorphBlend: " + std::to_string(vertices) + " vertices x " + std::to_string(aus) +
                           " AUs; both must be positive");
    }
    const std::size_t perVertex = std::size_t{24} * aus;
    // Multiples of 1024 vertices keep every piece's blend chunking regular.
    const auto perPiece =
        static_cast<std::uint32_t>(std::max<std::size_t>(1024, maxPieceBytes / perVertex / 1024 * 1024));
    for (std::uint32_t first = 0; first < vertices; first += perPiece) {
        const std::uint32_t count = std::min(perPiece, vertices - first);
        pieces_.push_back(Piece{first, count, std::make_unique<BlendKernel>(context, 2 * count, aus)});
    }
}

void DenseMorphBlend::setData(const PieceFiller& fill) {
    std::vector<float> base, deltas;
    for (Piece& piece : pieces_) {
        base.assign(std::size_t{6} * piece.count, 0.0f);
        deltas.assign(std::size_t{6} * piece.count * aus_, 0.0f);
        fill(piece.firstVertex, piece.count, base, deltas);
        if (base.size() != std::size_t{6} * piece.count || deltas.size() != std::size_t{6} * piece.count * aus_) {
            throw InvalidInput("DenseMorphBlend::setData: the filler changed the sizes of a piece");
        }
        piece.blend->setBase(base);
        piece.blend->setDisplacements(deltas);
    }
}

double DenseMorphBlend::run(std::span<const float> weights) {
    if (weights.size() != aus_) {
        throw InvalidInput("DenseMorphBlend::run: " + std::to_string(weights.size()) + " weights for " +
                           std::to_string(aus_) + " AUs");
    }
    translateVkErrors("running the dense morph blend", [&] {
        const vk::CommandBuffer cmd = runner_.begin();
        timer_.reset(cmd);
        timer_.start(cmd);
        for (const Piece& piece : pieces_) {
            piece.blend->record(cmd, weights);
        }
        timer_.stop(cmd);
        runner_.submitAndWait();
    });
    return timer_.milliseconds();
}

void DenseMorphBlend::result(std::vector<float>& positions, std::vector<float>& normals) const {
    positions.resize(std::size_t{3} * vertices_);
    normals.resize(std::size_t{3} * vertices_);
    for (const Piece& piece : pieces_) {
        const std::vector<float> r = piece.blend->result();
        std::copy_n(r.begin(), std::size_t{3} * piece.count, positions.begin() + std::size_t{3} * piece.firstVertex);
        std::copy_n(r.begin() + std::size_t{3} * piece.count, std::size_t{3} * piece.count,
                    normals.begin() + std::size_t{3} * piece.firstVertex);
    }
}

double DenseMorphBlend::bytesPerFrame() const {
    double bytes = 0.0;
    for (const Piece& piece : pieces_) {
        bytes += piece.blend->bytesPerBlend();
    }
    return bytes;
}

double DenseMorphBlend::rigBytes() const { return 24.0 * vertices_ * (aus_ + 1.0); }

} // namespace facsmap
