#include "delta_smoothing.hpp"
#include "facsmap/numerics/detail/vector_lanes.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <string>

namespace facsmap::detail {
namespace {

// One pass over a table of Shapes AUs; see the header. (A row of 1 AU is 64 bytes, of 2 AUs 96: unaligned vectors.)
template <int Shapes> FACSMAP_AVX2_CLONES void smoothOnce(Eigen::Index rows, const int* outer, const int* inner,
                                                          const double* value, const float* in, float* out) {
    constexpr auto width = static_cast<std::ptrdiff_t>(deltaRowWidth(Shapes));
    constexpr int vectors = static_cast<int>(width / 8);
    for (Eigen::Index i = 0; i < rows; ++i) {
        Floats8 sum[vectors];
        const int first = outer[i];
        const float* own = in + static_cast<std::ptrdiff_t>(inner[first]) * width;
        // Through a temporary, as the neighbours' rows: loaded into sum[] itself, GCC copies the row through the
        // stack in 16-byte pieces and reloads it whole (a store-forwarding stall per vector; 1.27x the pass time).
        for (int c = 0; c < vectors; ++c) {
            Floats8 lanes;
            loadLanes(lanes, own + 8 * c);
            sum[c] = lanes;
        }
        for (int k = first + 1; k < outer[i + 1]; ++k) {
            const float* row = in + static_cast<std::ptrdiff_t>(inner[k]) * width;
            for (int c = 0; c < vectors; ++c) {
                Floats8 lanes;
                loadLanes(lanes, row + 8 * c);
                sum[c] += lanes;
            }
        }
        // Every weight of the row is the same 1 / (m + 1): one multiply after the sum.
        const auto weight = static_cast<float>(value[first]);
        float* target = out + i * width;
        for (int c = 0; c < vectors; ++c) storeLanes(target + 8 * c, weight * sum[c]);
    }
}

template <int Shapes> void smoothPasses(const Eigen::SparseMatrix<double, Eigen::RowMajor>& averaging, int passes,
                                        float* table, float* partner) {
    float* current = table;
    float* next = partner;
    for (int pass = 0; pass < passes; ++pass) {
        smoothOnce<Shapes>(averaging.rows(), averaging.outerIndexPtr(), averaging.innerIndexPtr(), averaging.valuePtr(),
                           current, next);
        std::swap(current, next);
    }
    if (current != table) {
        std::copy(current, current + deltaRowWidth(Shapes) * static_cast<std::size_t>(averaging.rows()), table);
    }
}

} // namespace

void smoothDeltas(const Eigen::SparseMatrix<double, Eigen::RowMajor>& averaging, std::size_t shapes, int passes,
                  float* table, float* partner) {
    if (!averaging.isCompressed()) {
        throw InvalidInput("smoothDeltas: the averaging matrix is not compressed");
    }
    for (Eigen::Index i = 0; i < averaging.rows(); ++i) {
        if (averaging.outerIndexPtr()[i + 1] == averaging.outerIndexPtr()[i]) {
            throw InvalidInput("smoothDeltas: row " + std::to_string(i) + " of the averaging matrix is empty");
        }
    }
    switch (shapes) {
    case 0:
        return;
    case 1:
        return smoothPasses<1>(averaging, passes, table, partner);
    case 2:
        return smoothPasses<2>(averaging, passes, table, partner);
    case 3:
        return smoothPasses<3>(averaging, passes, table, partner);
    case 4:
        return smoothPasses<4>(averaging, passes, table, partner);
    case 5:
        return smoothPasses<5>(averaging, passes, table, partner);
    case 6:
        return smoothPasses<6>(averaging, passes, table, partner);
    case 7:
        return smoothPasses<7>(averaging, passes, table, partner);
    case 8:
        return smoothPasses<8>(averaging, passes, table, partner);
    default:
        throw InvalidInput("smoothDeltas: " + std::to_string(shapes) + " shapes in one table, at most " +
                           std::to_string(kMaxSmoothedTogether));
    }
}

} // namespace facsmap::detail
