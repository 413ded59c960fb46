// The smoothing of the transform deviations (solver/src/delta_smoothing.hpp): the passes of the 1-ring averaging
// matrix, in single precision, with an AU's result independent of the AUs that share its table.

#include "delta_smoothing.hpp"

#include "procedural_meshes.hpp"

#include "facsmap/solver/deviation_transfer.hpp"
#include "facsmap/solver/error.hpp"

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
    std::vector<float> together(9 * shapes * n);
    for (float& d : together) d = g(rng);
    const std::vector<float> original = together;
    std::vector<float> partner(together.size());
    detail::smoothDeltas(averaging, shapes, passes, together.data(), partner.data());

    for (std::size_t a = 0; a < shapes; ++a) {
        // The same AU alone (and for a = 2, with one other) gives the same bits.
        std::vector<float> alone(9 * n);
        Eigen::MatrixXd reference(static_cast<Eigen::Index>(n), 9);
        for (std::size_t i = 0; i < n; ++i) {
            for (int c = 0; c < 9; ++c) {
                alone[9 * i + c] = original[9 * (shapes * i + a) + c];
                reference(static_cast<Eigen::Index>(i), c) = alone[9 * i + c];
            }
        }
        std::vector<float> alonePartner(alone.size());
        detail::smoothDeltas(averaging, 1, passes, alone.data(), alonePartner.data());
        for (int pass = 0; pass < passes; ++pass) reference = (averaging * reference).eval();
        double worst = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            for (int c = 0; c < 9; ++c) {
                ASSERT_EQ(alone[9 * i + c], together[9 * (shapes * i + a) + c]) << "AU " << a << " vertex " << i;
                worst = std::max(worst, std::abs(alone[9 * i + c] - reference(static_cast<Eigen::Index>(i), c)));
            }
        }
        // Single precision against double: ~1e-7 of the deviations' size (0.1), not more.
        EXPECT_LT(worst, 1e-6) << "AU " << a;
    }
    std::vector<float> pair(9 * 2 * n);
    for (std::size_t i = 0; i < n; ++i) {
        for (int c = 0; c < 9; ++c) {
            pair[9 * (2 * i) + c] = original[9 * (shapes * i + 2) + c];
            pair[9 * (2 * i + 1) + c] = original[9 * (shapes * i + 5) + c];
        }
    }
    std::vector<float> pairPartner(pair.size());
    detail::smoothDeltas(averaging, 2, passes, pair.data(), pairPartner.data());
    for (std::size_t i = 0; i < n; ++i) {
        for (int c = 0; c < 9; ++c) {
            ASSERT_EQ(pair[9 * (2 * i) + c], together[9 * (shapes * i + 2) + c]);
            ASSERT_EQ(pair[9 * (2 * i + 1) + c], together[9 * (shapes * i + 5) + c]);
        }
    }
}

TEST(DeltaSmoothing, OddPassCountsEndInTheTableAndTooManyShapesAreRefused) {
    const Mesh grid = test::bumpyGrid(9, 0.3);
    const TransferSource source(grid.positions, grid.triangles());
    const auto n = static_cast<std::size_t>(grid.vertexCount());
    std::vector<float> table(9 * n, 0.0f);
    table[9 * 40] = 1.0f; // one deviation entry at one vertex
    std::vector<float> partner(table.size(), -7.0f);
    detail::smoothDeltas(source.ringAveraging(), 1, 3, table.data(), partner.data());
    double total = 0.0;
    for (std::size_t i = 0; i < n; ++i) total += table[9 * i];
    EXPECT_GT(total, 0.5); // spread over its 3-ring, not left in the partner
    EXPECT_LT(table[9 * 40], 1.0f);
    std::vector<float> big(9 * (detail::kMaxSmoothedTogether + 1) * n);
    std::vector<float> bigPartner(big.size());
    EXPECT_THROW(detail::smoothDeltas(source.ringAveraging(), detail::kMaxSmoothedTogether + 1, 1, big.data(),
                                      bigPartner.data()),
                 InvalidInput);
}

} // namespace
} // namespace facsmap
