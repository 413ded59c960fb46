#include "facsmap/numerics/prefactored_solver.hpp"

#include "facsmap/core/error.hpp"

#include <Eigen/SparseCholesky>

#include "cholmod_backend.hpp"
#include "facsmap/core/detail/parallel_for.hpp"
#include "facsmap/numerics/detail/vector_lanes.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>
#include <vector>

namespace facsmap {

namespace {

using Ldlt = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower>;
using RowMajorL = Eigen::SparseMatrix<double, Eigen::RowMajor>;

using detail::Doubles4;

// sum += Sign * sum_k value[k] y_inner[k] over k in [begin, end) with inner[k] > after, the rows of y 4 * Vectors
// doubles apart: one row of a gathering sweep or product, summed in vector registers.
template <int Vectors, int Sign> inline void gatherRow(Doubles4 (&sum)[Vectors], const double* y, const int* inner,
                                                       const double* value, int begin, int end, Eigen::Index after) {
    for (int k = begin; k < end; ++k) {
        const Eigen::Index r = inner[k];
        if (r <= after) continue;
        const double* yr = y + r * (4 * Vectors);
        const double v = value[k];
        for (int c = 0; c < Vectors; ++c) {
            Doubles4 lanes;
            detail::loadLanes(lanes, yr + 4 * c);
            if constexpr (Sign < 0) {
                sum[c] -= v * lanes;
            } else {
                sum[c] += v * lanes;
            }
        }
    }
}

// y_i -= sum_k value[k] y_inner[k] over k in [begin, end) with inner[k] > after: one row of a sweep, y_i loaded and
// stored once.
template <int Vectors> inline void subtractGathered(double* y, Eigen::Index i, const int* inner, const double* value,
                                                    int begin, int end, Eigen::Index after) {
    double* yi = y + i * (4 * Vectors);
    Doubles4 sum[Vectors];
    // Through a temporary: loaded into sum[] itself, GCC copies the row through the stack (see delta_smoothing.cpp).
    for (int c = 0; c < Vectors; ++c) {
        Doubles4 lanes;
        detail::loadLanes(lanes, yi + 4 * c);
        sum[c] = lanes;
    }
    gatherRow<Vectors, -1>(sum, y, inner, value, begin, end, after);
    for (int c = 0; c < Vectors; ++c) detail::storeLanes(yi + 4 * c, sum[c]);
}

// The sweeps of P^T L^-T D^-1 L^-1 P for a row-major block y of 4 * Vectors columns. Both sweeps gather: row i takes
// sum_j L_ij y_j (forward, from `rows`, L's strictly lower triangle by rows) or sum_r L_ri y_r (backward, L's own
// columns) into vector registers and stores once. Eigen's forward sweep scatters, a load and a store of y per factor
// entry; the gather applies the same updates to each y_i in the same order (ascending j), so every column gets
// exactly Eigen's operations and the result is bit-identical to ldlt.solve(rhs), at half the time (ICT template,
// 105 columns on one core: 8.8 ms against 17.5).
template <int Vectors>
FACSMAP_AVX2_CLONES void sweeps(const Ldlt& ldlt, const RowMajorL& rows, const Eigen::VectorXd& inverseD, double* y) {
    constexpr int width = 4 * Vectors;
    const Eigen::Index n = rows.rows();
    for (Eigen::Index i = 0; i < n; ++i) { // rows: strictly lower already
        subtractGathered<Vectors>(y, i, rows.innerIndexPtr(), rows.valuePtr(), rows.outerIndexPtr()[i],
                                  rows.outerIndexPtr()[i + 1], -1);
    }
    for (Eigen::Index i = 0; i < n; ++i) {
        for (int c = 0; c < width; ++c) y[i * width + c] *= inverseD[i];
    }
    const Eigen::SparseMatrix<double>& l = ldlt.matrixL().nestedExpression();
    for (Eigen::Index i = n - 1; i >= 0; --i) { // column i of L below its diagonal
        subtractGathered<Vectors>(y, i, l.innerIndexPtr(), l.valuePtr(), l.outerIndexPtr()[i], l.outerIndexPtr()[i + 1],
                                  i);
    }
}

constexpr Eigen::Index kMaxSolveBlock = 32; // columns per sweep: 8 vectors of sums, within AVX2's 16 registers

// Whether a block's right-hand side and solution were finite: checked while they are copied anyway, on the worker,
// instead of two more serial passes over every column.
struct BlockCheck {
    bool rhsFinite = true;
    bool solutionFinite = true;
};

// x = A^-1 rhs for at most kMaxSolveBlock columns: the columns are permuted into a row-major block padded with zero
// columns to a multiple of 4, swept, and permuted back.
BlockCheck solveLdlt(const Ldlt& ldlt, const RowMajorL& rows, const Eigen::VectorXd& inverseD,
                     const Eigen::Ref<const Eigen::MatrixXd>& rhs, Eigen::Ref<Eigen::MatrixXd> x) {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const auto n = rhs.rows();
    const auto cols = rhs.cols();
    const Eigen::Index vectors = (cols + 3) / 4;
    const auto& p = ldlt.permutationP().indices();
    const auto permuted = [&](Eigen::Index i) { return p.size() > 0 ? static_cast<Eigen::Index>(p[i]) : i; };
    // Row i of rhs is row p[i] of y (and of the solution in y, row i of x). In chunks of rows so that both sides stay
    // in cache: the column-major side is read or written contiguously per column, the chunk's y rows are reused.
    constexpr Eigen::Index chunk = 64;
    BlockCheck check;
    RowMajor y(n, 4 * vectors);
    if (4 * vectors > cols) {
        y.rightCols(4 * vectors - cols).setZero();
    }
    for (Eigen::Index begin = 0; begin < n; begin += chunk) {
        const Eigen::Index end = std::min(n, begin + chunk);
        for (Eigen::Index c = 0; c < cols; ++c) {
            const double* from = rhs.col(c).data();
            for (Eigen::Index i = begin; i < end; ++i) {
                y(permuted(i), c) = from[i];
                check.rhsFinite = check.rhsFinite && std::isfinite(from[i]);
            }
        }
    }
    switch (vectors) {
    case 1:
        sweeps<1>(ldlt, rows, inverseD, y.data());
        break;
    case 2:
        sweeps<2>(ldlt, rows, inverseD, y.data());
        break;
    case 3:
        sweeps<3>(ldlt, rows, inverseD, y.data());
        break;
    case 4:
        sweeps<4>(ldlt, rows, inverseD, y.data());
        break;
    case 5:
        sweeps<5>(ldlt, rows, inverseD, y.data());
        break;
    case 6:
        sweeps<6>(ldlt, rows, inverseD, y.data());
        break;
    case 7:
        sweeps<7>(ldlt, rows, inverseD, y.data());
        break;
    case 8:
        sweeps<8>(ldlt, rows, inverseD, y.data());
        break;
    default:
        throw SolverError("solveLdlt: " + std::to_string(cols) + " columns in one block");
    }
    for (Eigen::Index begin = 0; begin < n; begin += chunk) {
        const Eigen::Index end = std::min(n, begin + chunk);
        for (Eigen::Index c = 0; c < cols; ++c) {
            double* to = x.col(c).data();
            for (Eigen::Index i = begin; i < end; ++i) {
                to[i] = y(permuted(i), c);
                check.solutionFinite = check.solutionFinite && std::isfinite(to[i]);
            }
        }
    }
    return check;
}

// Squared norms, per column of a row-major block of 4 * Vectors columns, of A x - b and of b, A given by all its rows
// (both triangles). Gathered like the sweeps: (A x)_i is summed in registers, so no product matrix is written.
template <int Vectors> FACSMAP_AVX2_CLONES void residualNorms(const RowMajorL& a, const double* x, const double* b,
                                                              double* residualSquared, double* rhsSquared) {
    constexpr int width = 4 * Vectors;
    Doubles4 residual[Vectors] = {};
    Doubles4 right[Vectors] = {};
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
        Doubles4 sum[Vectors] = {};
        gatherRow<Vectors, 1>(sum, x, a.innerIndexPtr(), a.valuePtr(), a.outerIndexPtr()[i], a.outerIndexPtr()[i + 1],
                              -1);
        for (int c = 0; c < Vectors; ++c) {
            Doubles4 bi;
            detail::loadLanes(bi, b + i * width + 4 * c);
            const Doubles4 r = sum[c] - bi;
            residual[c] += r * r;
            right[c] += bi * bi;
        }
    }
    std::memcpy(residualSquared, residual, sizeof(residual));
    std::memcpy(rhsSquared, right, sizeof(right));
}

// body(first, count) for consecutive blocks of at most `maxBlock` of `columns` columns, the blocks spread over the
// cores. The block count is a multiple of the core count and the blocks are of equal size (within one column), so
// every core gets the same share: 105 columns in blocks of 32 gave one of two cores 64 columns and the other 41.
// Blocks have at least `minBlock` columns where there are that many (a sweep costs the same for 1 to 4 columns).
// Columns are independent, so the result is the same for any thread count.
template <class Body> void forColumnBlocks(Eigen::Index columns, Eigen::Index maxBlock, Eigen::Index minBlock,
                                           unsigned threads, const Body& body) {
    if (columns <= 0) {
        return;
    }
    const auto cores = static_cast<Eigen::Index>(threads != 0 ? threads : detail::coreCount());
    const Eigen::Index rounds = (columns + cores * maxBlock - 1) / (cores * maxBlock);
    const Eigen::Index blocks = std::max<Eigen::Index>(1, std::min(columns / minBlock, cores * rounds));
    const Eigen::Index base = columns / blocks;
    const Eigen::Index extra = columns % blocks; // the first `extra` blocks take one column more
    detail::parallelFor(
        static_cast<std::size_t>(blocks),
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t b = begin; b < end; ++b) {
                const auto k = static_cast<Eigen::Index>(b);
                body(k * base + std::min(k, extra), base + (k < extra ? 1 : 0));
            }
        },
        1, static_cast<std::size_t>(cores));
}

// The strictly lower triangle of a column-major factor, by rows (columns ascending in each row): a counting
// transpose, several times faster than Eigen's generic assignment through a triangular view.
RowMajorL rowsOfStrictlyLower(const Eigen::SparseMatrix<double>& l) {
    const Eigen::Index n = l.cols();
    std::vector<int> outer(static_cast<std::size_t>(n) + 1, 0);
    for (Eigen::Index c = 0; c < n; ++c) {
        for (Eigen::SparseMatrix<double>::InnerIterator it(l, c); it; ++it) {
            if (it.row() > c) ++outer[static_cast<std::size_t>(it.row()) + 1];
        }
    }
    for (std::size_t r = 0; r < static_cast<std::size_t>(n); ++r) outer[r + 1] += outer[r];
    // Written straight into the result's arrays (a copy from an Eigen::Map goes entry by entry).
    RowMajorL rows(n, n);
    rows.resizeNonZeros(outer.back());
    std::copy(outer.begin(), outer.end(), rows.outerIndexPtr());
    std::vector<int> next(outer.begin(), outer.end() - 1);
    for (Eigen::Index c = 0; c < n; ++c) {
        for (Eigen::SparseMatrix<double>::InnerIterator it(l, c); it; ++it) {
            if (it.row() > c) {
                const int at = next[static_cast<std::size_t>(it.row())]++;
                rows.innerIndexPtr()[at] = static_cast<int>(c);
                rows.valuePtr()[at] = it.value();
            }
        }
    }
    return rows;
}

} // namespace

struct PrefactoredSolver::Impl {
    bool useCholmod = false;
    // CHOLMOD keeps workspace in its common struct: solves must not run concurrently on one factor.
    std::optional<detail::CholmodLlt> cholmod;
    std::mutex mutex;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
    RowMajorL rows;           // L's strictly lower triangle by rows, for the gathering forward sweep
    Eigen::VectorXd inverseD; // D^-1
};

PrefactoredSolver::PrefactoredSolver(const Eigen::SparseMatrix<double>& matrix, SolverBackend backend)
    : impl_(std::make_unique<Impl>()), size_(matrix.rows()) {
    if (!detail::haveCholmod() && backend == SolverBackend::Cholmod) {
        throw InvalidInput("PrefactoredSolver: this build has no CHOLMOD");
    }
    impl_->useCholmod = detail::haveCholmod() && backend != SolverBackend::EigenLdlt;
    if (matrix.rows() != matrix.cols()) {
        throw SolverError("PrefactoredSolver: matrix is " + std::to_string(matrix.rows()) + " x " +
                          std::to_string(matrix.cols()) + ", not square");
    }
    if (matrix.rows() == 0) {
        throw SolverError("PrefactoredSolver: empty matrix");
    }
    // Checked in every build: a NaN would otherwise surface as a garbage solution far from its cause.
    for (Eigen::Index k = 0; k < matrix.nonZeros(); ++k) {
        if (!std::isfinite(matrix.valuePtr()[k])) {
            throw SolverError("PrefactoredSolver: matrix has a non-finite entry");
        }
    }
    // Both factorisations read the lower triangle only; the residual gathers whole rows of both triangles.
    matrix_ = matrix.triangularView<Eigen::Lower>();
    matrix_.makeCompressed();
    const Eigen::SparseMatrix<double> strictlyLower = matrix_.triangularView<Eigen::StrictlyLower>();
    full_ = Eigen::SparseMatrix<double, Eigen::RowMajor>(matrix_) +
            Eigen::SparseMatrix<double, Eigen::RowMajor>(strictlyLower.transpose());
    full_.makeCompressed();
    if (impl_->useCholmod) {
        // A non-positive-definite matrix is reported through SolverError below; keep CHOLMOD itself quiet on stderr.
        detail::CholmodSettings settings;
        settings.quiet = true;
        impl_->cholmod.emplace(settings);
        if (!impl_->cholmod->compute(matrix_)) {
            throw SolverError("PrefactoredSolver: factorisation failed (matrix not symmetric positive definite)");
        }
        pivotRatio_ = std::numeric_limits<double>::quiet_NaN();
        return;
    }
    impl_->ldlt.compute(matrix_);
    if (impl_->ldlt.info() != Eigen::Success) {
        throw SolverError("PrefactoredSolver: factorisation failed (matrix not symmetric positive definite)");
    }
    // LDL^T succeeds on indefinite matrices; positive definiteness means every pivot of D is positive.
    const Eigen::VectorXd d = impl_->ldlt.vectorD();
    const double scale = d.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < d.size(); ++i) {
        if (!(d[i] > 1e-14 * scale)) {
            throw SolverError("PrefactoredSolver: matrix is not positive definite (pivot " + std::to_string(i) +
                              " is " + std::to_string(d[i]) + ")");
        }
    }
    pivotRatio_ = scale / d.minCoeff();
    impl_->rows = rowsOfStrictlyLower(impl_->ldlt.matrixL().nestedExpression());
    impl_->inverseD = d.cwiseInverse();
}

PrefactoredSolver::~PrefactoredSolver() = default;
PrefactoredSolver::PrefactoredSolver(PrefactoredSolver&&) noexcept = default;
PrefactoredSolver& PrefactoredSolver::operator=(PrefactoredSolver&&) noexcept = default;

Eigen::MatrixXd PrefactoredSolver::solve(const Eigen::MatrixXd& rhs, unsigned threads) const {
    if (rhs.rows() != size_) {
        throw SolverError("PrefactoredSolver::solve: right-hand side has " + std::to_string(rhs.rows()) +
                          " rows, the matrix " + std::to_string(size_));
    }
    bool rhsFinite = true;
    bool solutionFinite = true;
    Eigen::MatrixXd x;
    if (impl_->useCholmod) {
        rhsFinite = rhs.allFinite();
        if (rhsFinite) {
            const std::lock_guard<std::mutex> lock(impl_->mutex);
            if (!impl_->cholmod->solve(rhs, x)) {
                throw SolverError("PrefactoredSolver::solve: back-substitution failed");
            }
            solutionFinite = x.allFinite();
        }
    } else {
        x.resize(rhs.rows(), rhs.cols());
        std::vector<BlockCheck> checks(static_cast<std::size_t>(rhs.cols()));
        forColumnBlocks(rhs.cols(), kMaxSolveBlock, 4, threads, [&](Eigen::Index first, Eigen::Index count) {
            checks[static_cast<std::size_t>(first)] = solveLdlt(
                impl_->ldlt, impl_->rows, impl_->inverseD, rhs.middleCols(first, count), x.middleCols(first, count));
        });
        for (const BlockCheck& check : checks) {
            rhsFinite = rhsFinite && check.rhsFinite;
            solutionFinite = solutionFinite && check.solutionFinite;
        }
    }
    if (!rhsFinite) {
        throw SolverError("PrefactoredSolver::solve: right-hand side has a non-finite entry");
    }
    if (!solutionFinite) {
        throw SolverError("PrefactoredSolver::solve: solution is not finite");
    }
    return x;
}

double PrefactoredSolver::residual(const Eigen::MatrixXd& solution, const Eigen::MatrixXd& rhs,
                                   unsigned threads) const {
    // |A x - b| / |b| per column, the worst over the columns (an order-free maximum). Blocks of at most 16 columns
    // in row-major copies, padded with zero columns to a multiple of 4; each column sees the same operations in the
    // same order whatever block it is in.
    if (solution.rows() != size_ || rhs.rows() != size_ || solution.cols() != rhs.cols()) {
        throw SolverError("PrefactoredSolver::residual: solution " + std::to_string(solution.rows()) + " x " +
                          std::to_string(solution.cols()) + " and right-hand side " + std::to_string(rhs.rows()) +
                          " x " + std::to_string(rhs.cols()) + " do not match the " + std::to_string(size_) +
                          "-row matrix");
    }
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    std::vector<double> worst(static_cast<std::size_t>(rhs.cols()), 0.0);
    forColumnBlocks(rhs.cols(), 16, 4, threads, [&](Eigen::Index first, Eigen::Index count) {
        const Eigen::Index vectors = (count + 3) / 4;
        RowMajor x = RowMajor::Zero(size_, 4 * vectors);
        RowMajor b = RowMajor::Zero(size_, 4 * vectors);
        x.leftCols(count) = solution.middleCols(first, count);
        b.leftCols(count) = rhs.middleCols(first, count);
        double residualSquared[16];
        double rhsSquared[16];
        switch (vectors) {
        case 1:
            residualNorms<1>(full_, x.data(), b.data(), residualSquared, rhsSquared);
            break;
        case 2:
            residualNorms<2>(full_, x.data(), b.data(), residualSquared, rhsSquared);
            break;
        case 3:
            residualNorms<3>(full_, x.data(), b.data(), residualSquared, rhsSquared);
            break;
        case 4:
            residualNorms<4>(full_, x.data(), b.data(), residualSquared, rhsSquared);
            break;
        default:
            throw SolverError("PrefactoredSolver::residual: " + std::to_string(count) + " columns in one block");
        }
        for (Eigen::Index c = 0; c < count; ++c) {
            const double norm = std::sqrt(rhsSquared[c]);
            worst[static_cast<std::size_t>(first + c)] = norm > 0.0 ? std::sqrt(residualSquared[c]) / norm : 0.0;
        }
    });
    return worst.empty() ? 0.0 : *std::max_element(worst.begin(), worst.end());
}

std::string PrefactoredSolver::backend() const { return impl_->useCholmod ? "cholmod" : "eigen-ldlt"; }

} // namespace facsmap
