#pragma once
// Private: the smoothing of the per-vertex transform deviations Delta = T - I, the largest per-AU cost of a transfer.
//
// Several AUs are smoothed together: row i of the table holds every AU's 9 numbers of vertex i (the transfer lays
// them entry by entry, the AUs of an entry side by side, as its lane-wise right-hand side reads them; the smoothing
// does not care), so each neighbour's row is one contiguous read that serves all of them, and the sums stay in
// vector registers. In single precision: Delta is smoothed, not T, so a still region stays exactly zero and the
// rounding is relative to the deviation itself (~1e-7 of it, far below the method's error); it halves the bytes each
// pass moves. About 3.5x faster than the double, one-AU-at-a-time product it replaces (docs/tuning.md).

#include <Eigen/SparseCore>

#include <cstddef>

namespace facsmap::detail {

// The most AUs one table holds (8 x 9 floats: nine 8-wide vector sums, within the 16 registers of AVX2).
constexpr std::size_t kMaxSmoothedTogether = 8;

// The floats of one vertex's row in a table of `shapes` AUs: their 9 x shapes numbers side by side, padded to whole
// 8-float vectors (the padding must be zero; it keeps the sums free of a scalar tail, docs/tuning.md).
constexpr std::size_t deltaRowWidth(std::size_t shapes) { return (9 * shapes + 7) / 8 * 8; }

// `passes` of out_i = w_i sum_{j in row i} in_j (the rows of `averaging`: the vertex and its 1-ring, every weight of a
// row equal) over a table of deltaRowWidth(shapes) floats per vertex, ping-ponging between `table` and `partner`
// (both vertexCount rows); the result ends in `table`. Each column's sums are taken in the row's order whatever
// `shapes` is, so an AU's result does not depend on which AUs share its table.
void smoothDeltas(const Eigen::SparseMatrix<double, Eigen::RowMajor>& averaging, std::size_t shapes, int passes,
                  float* table, float* partner);

} // namespace facsmap::detail
