// The smoothing of the transform deviations (solver/transfer/src/delta_smoothing.hpp): the passes of the 1-ring averaging
// matrix, in single precision, with an AU's result independent of the AUs that share its table (and of the padding
// of its rows).

#include "delta_smoothing.hpp"

#include "procedural_meshes.hpp"

#include "facsmap/transfer/deviation_transfer.hpp"
#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace facsmap {
namespace {

TEST(DeltaSmoothing, MatchesTheDoublePassesAndIgnoresTheCompany) {
    const Mesh grid = test::bumpyGrid(17, 0.3);
    const auto triangles = grid.triangles();
    const TransferSource source(grid.positions, triangles);
    const auto& averaging = source.ringAveraging();
    const auto n = static_cast<std::size_t>(grid.vertexCount());
    constexpr std::size_t shapes = detail::kMaxSmoothedTogether;
    constexpr int passes = 20;
    std::mt19937 rng(5);
    std::normal_distribution<float> g(0.0f, 0.1f);
    const std::size_t width = detail::deltaRowWidth(shapes);
    std::vector<float> together(width * n);
    for (float& d : together) d = g(rng);
    const std::vector<float> original = together;
    std::vector<float> partner(together.size());
    detail::smoothDeltas(averaging, shapes, passes, together.data(), partner.data());

    for (std::size_t a = 0; a < shapes; ++a) {
        // The same AU alone (and for a = 2, with one other) gives the same bits.
        const std::size_t aloneWidth = detail::deltaRowWidth(1);
        std::vector<float> alone(aloneWidth * n, 0.0f); // zero padding
        Eigen::MatrixXd reference(static_cast<Eigen::Index>(n), 9);
        for (std::size_t i = 0; i < n; ++i) {
            for (int c = 0; c < 9; ++c) {
                alone[aloneWidth * i + c] = original[width * i + 9 * a + c];
                reference(static_cast<Eigen::Index>(i), c) = alone[aloneWidth * i + c];
            }
        }
        std::vector<float> alonePartner(alone.size());
        detail::smoothDeltas(averaging, 1, passes, alone.data(), alonePartner.data());
        for (int pass = 0; pass < passes; ++pass) reference = (averaging * reference).eval();
        double worst = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            for (int c = 0; c < 9; ++c) {
                ASSERT_EQ(alone[aloneWidth * i + c], together[width * i + 9 * a + c]) << "AU " << a << " vertex " << i;
                const double exact = reference(static_cast<Eigen::Index>(i), c);
                worst = std::max(worst, std::abs(alone[aloneWidth * i + c] - exact));
            }
        }
        // Single precision against double: ~1e-7 of the deviations' size (0.1), not more.
        EXPECT_LT(worst, 1e-6) << "AU " << a;
    }
    const std::size_t pairWidth = detail::deltaRowWidth(2);
    std::vector<float> pair(pairWidth * n, 0.0f);
    for (std::size_t i = 0; i < n; ++i) {
        for (int c = 0; c < 9; ++c) {
            pair[pairWidth * i + c] = original[width * i + 9 * 2 + c];
            pair[pairWidth * i + 9 + c] = original[width * i + 9 * 5 + c];
        }
    }
    std::vector<float> pairPartner(pair.size());
    detail::smoothDeltas(averaging, 2, passes, pair.data(), pairPartner.data());
    for (std::size_t i = 0; i < n; ++i) {
        for (int c = 0; c < 9; ++c) {
            ASSERT_EQ(pair[pairWidth * i + c], together[width * i + 9 * 2 + c]);
            ASSERT_EQ(pair[pairWidth * i + 9 + c], together[width * i + 9 * 5 + c]);
        }
    }
}

TEST(DeltaSmoothing, OddPassCountsEndInTheTableAndTooManyShapesAreRefused) {
    const Mesh grid = test::bumpyGrid(9, 0.3);
    const TransferSource source(grid.positions, grid.triangles());
    const auto n = static_cast<std::size_t>(grid.vertexCount());
    const std::size_t width = detail::deltaRowWidth(1);
    std::vector<float> table(width * n, 0.0f);
    table[width * 40] = 1.0f; // one deviation entry at one vertex
    std::vector<float> partner(table.size(), -7.0f);
    detail::smoothDeltas(source.ringAveraging(), 1, 3, table.data(), partner.data());
    double total = 0.0;
    for (std::size_t i = 0; i < n; ++i) total += table[width * i];
    EXPECT_GT(total, 0.5); // spread over its 3-ring, not left in the partner
    EXPECT_LT(table[width * 40], 1.0f);
    std::vector<float> big(detail::deltaRowWidth(detail::kMaxSmoothedTogether + 1) * n);
    std::vector<float> bigPartner(big.size());
    EXPECT_THROW(detail::smoothDeltas(source.ringAveraging(), detail::kMaxSmoothedTogether + 1, 1, big.data(),
                                      bigPartner.data()),
                 InvalidInput);
}

} // namespace
} // namespace facsmap
