#include "facsmap/solver/prefactored_solver.hpp"

#include "facsmap/solver/error.hpp"

#include <Eigen/SparseCholesky>
#ifdef FACSMAP_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include "parallel_for.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <vector>

namespace facsmap {

namespace {

using Ldlt = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower>;

// P^T L^-T D^-1 L^-1 P b for all columns at once. Eigen's own solve sweeps the factor once per column; here every
// sweep updates whole rows of a row-major copy, so L is read once and the column loop is contiguous. Each column sees
// exactly Eigen's operations in Eigen's order, so the result is bit-identical to ldlt.solve(rhs).
void solveLdlt(const Ldlt& ldlt, const Eigen::Ref<const Eigen::MatrixXd>& rhs, Eigen::Ref<Eigen::MatrixXd> x) {
    using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::SparseMatrix<double>& l = ldlt.matrixL().nestedExpression();
    const auto n = rhs.rows();
    const auto cols = rhs.cols();
    const auto& p = ldlt.permutationP().indices();
    RowMajor y(n, cols);
    if (p.size() > 0) {
        for (Eigen::Index i = 0; i < n; ++i) y.row(p[i]) = rhs.row(i);
    } else {
        y = rhs;
    }
    const int* outer = l.outerIndexPtr();
    const int* inner = l.innerIndexPtr();
    const double* value = l.valuePtr();
    // Unit lower: forward substitution, column by column of L.
    for (Eigen::Index i = 0; i < n; ++i) {
        const double* yi = y.data() + i * cols;
        for (int k = outer[i]; k < outer[i + 1]; ++k) {
            const Eigen::Index r = inner[k];
            if (r <= i) continue;
            double* yr = y.data() + r * cols;
            const double v = value[k];
            for (Eigen::Index c = 0; c < cols; ++c) yr[c] -= yi[c] * v;
        }
    }
    const Eigen::VectorXd inverse = ldlt.vectorD().cwiseInverse();
    for (Eigen::Index i = 0; i < n; ++i) y.row(i) *= inverse[i];
    // Unit upper L^T: backward substitution, row i of L^T is column i of L.
    for (Eigen::Index i = n - 1; i >= 0; --i) {
        double* yi = y.data() + i * cols;
        for (int k = outer[i]; k < outer[i + 1]; ++k) {
            const Eigen::Index r = inner[k];
            if (r <= i) continue;
            const double* yr = y.data() + r * cols;
            const double v = value[k];
            for (Eigen::Index c = 0; c < cols; ++c) yi[c] -= v * yr[c];
        }
    }
    const auto& pinv = ldlt.permutationPinv().indices();
    if (pinv.size() > 0) {
        for (Eigen::Index i = 0; i < n; ++i) x.row(pinv[i]) = y.row(i);
    } else {
        x = y;
    }
}

// body(first, count) for consecutive blocks of at most `maxBlock` of `columns` columns, the blocks spread over the
// cores. The block count is a multiple of the core count and the blocks are of equal size (within one column), so
// every core gets the same share: 105 columns in blocks of 32 gave one of two cores 64 columns and the other 41.
// Columns are independent, so the result is the same for any thread count.
template <class Body> void forColumnBlocks(Eigen::Index columns, Eigen::Index maxBlock, const Body& body) {
    if (columns <= 0) {
        return;
    }
    const auto cores = static_cast<Eigen::Index>(detail::coreCount());
    const Eigen::Index rounds = (columns + cores * maxBlock - 1) / (cores * maxBlock);
    const Eigen::Index blocks = std::min(columns, cores * rounds);
    const Eigen::Index base = columns / blocks;
    const Eigen::Index extra = columns % blocks; // the first `extra` blocks take one column more
    detail::parallelFor(static_cast<std::size_t>(blocks), [&](std::size_t begin, std::size_t end) {
        for (std::size_t b = begin; b < end; ++b) {
            const auto k = static_cast<Eigen::Index>(b);
            body(k * base + std::min(k, extra), base + (k < extra ? 1 : 0));
        }
    }, 1);
}

} // namespace

struct PrefactoredSolver::Impl {
    bool useCholmod = false;
#ifdef FACSMAP_HAVE_CHOLMOD
    // CHOLMOD keeps workspace in its common struct: solves must not run concurrently on one factor.
    Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> cholmod;
    std::mutex mutex;
#endif
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt;
};

PrefactoredSolver::PrefactoredSolver(const Eigen::SparseMatrix<double>& matrix, SolverBackend backend)
    : impl_(std::make_unique<Impl>()), size_(matrix.rows()) {
#ifdef FACSMAP_HAVE_CHOLMOD
    impl_->useCholmod = backend != SolverBackend::EigenLdlt;
#else
    if (backend == SolverBackend::Cholmod) {
        throw InvalidInput("PrefactoredSolver: this build has no CHOLMOD");
    }
#endif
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
    // Both factorisations read the lower triangle only; keeping only it halves the residual's reads.
    matrix_ = matrix.triangularView<Eigen::Lower>();
    matrix_.makeCompressed();
#ifdef FACSMAP_HAVE_CHOLMOD
    if (impl_->useCholmod) {
        // A non-positive-definite matrix is reported through SolverError below; keep CHOLMOD itself quiet on stderr.
        impl_->cholmod.cholmod().print = 0;
        impl_->cholmod.compute(matrix_);
        if (impl_->cholmod.info() != Eigen::Success) {
            throw SolverError("PrefactoredSolver: factorisation failed (matrix not symmetric positive definite)");
        }
        return;
    }
#endif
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
}

PrefactoredSolver::~PrefactoredSolver() = default;
PrefactoredSolver::PrefactoredSolver(PrefactoredSolver&&) noexcept = default;
PrefactoredSolver& PrefactoredSolver::operator=(PrefactoredSolver&&) noexcept = default;

Eigen::MatrixXd PrefactoredSolver::solve(const Eigen::MatrixXd& rhs) const {
    if (rhs.rows() != size_) {
        throw SolverError("PrefactoredSolver::solve: right-hand side has " + std::to_string(rhs.rows()) +
                          " rows, the matrix " + std::to_string(size_));
    }
    if (!rhs.allFinite()) {
        throw SolverError("PrefactoredSolver::solve: right-hand side has a non-finite entry");
    }
    Eigen::MatrixXd x;
#ifdef FACSMAP_HAVE_CHOLMOD
    if (impl_->useCholmod) {
        const std::lock_guard<std::mutex> lock(impl_->mutex);
        x = impl_->cholmod.solve(rhs);
        if (impl_->cholmod.info() != Eigen::Success) {
            throw SolverError("PrefactoredSolver::solve: back-substitution failed");
        }
    }
#endif
    if (!impl_->useCholmod) {
        // Blocks of at most 32 columns keep a worker's rows in cache while it sweeps the factor.
        x.resize(rhs.rows(), rhs.cols());
        forColumnBlocks(rhs.cols(), 32, [&](Eigen::Index first, Eigen::Index count) {
            solveLdlt(impl_->ldlt, rhs.middleCols(first, count), x.middleCols(first, count));
        });
    }
    if (!x.allFinite()) {
        throw SolverError("PrefactoredSolver::solve: solution is not finite");
    }
    return x;
}

double PrefactoredSolver::residual(const Eigen::MatrixXd& solution, const Eigen::MatrixXd& rhs) const {
    // A x from the stored lower triangle: a_ij x_j goes to row i and, off the diagonal, a_ij x_i to row j. One column
    // at a time into a reused vector (Eigen's symmetric product made a temporary of 16 solution columns per block and
    // cost a sizeable share of a transfer). The worst is taken per column and then over columns, an order-free maximum.
    if (solution.rows() != size_ || rhs.rows() != size_ || solution.cols() != rhs.cols()) {
        throw SolverError("PrefactoredSolver::residual: solution " + std::to_string(solution.rows()) + " x " +
                          std::to_string(solution.cols()) + " and right-hand side " + std::to_string(rhs.rows()) +
                          " x " + std::to_string(rhs.cols()) + " do not match the " + std::to_string(size_) +
                          "-row matrix");
    }
    std::vector<double> worst(static_cast<std::size_t>(rhs.cols()), 0.0);
    const int* outer = matrix_.outerIndexPtr();
    const int* inner = matrix_.innerIndexPtr();
    const double* value = matrix_.valuePtr();
    forColumnBlocks(rhs.cols(), 16, [&](Eigen::Index first, Eigen::Index count) {
        Eigen::VectorXd product(size_);
        for (Eigen::Index c = first; c < first + count; ++c) {
            product.setZero();
            const double* x = solution.col(c).data();
            for (Eigen::Index j = 0; j < size_; ++j) {
                const double xj = x[j];
                double transposed = 0.0;
                for (int k = outer[j]; k < outer[j + 1]; ++k) {
                    const int i = inner[k];
                    product[i] += value[k] * xj;
                    if (i != j) transposed += value[k] * x[i];
                }
                product[j] += transposed;
            }
            const double norm = rhs.col(c).norm();
            worst[static_cast<std::size_t>(c)] = norm > 0.0 ? (product - rhs.col(c)).norm() / norm : 0.0;
        }
    });
    return worst.empty() ? 0.0 : *std::max_element(worst.begin(), worst.end());
}

std::string PrefactoredSolver::backend() const { return impl_->useCholmod ? "cholmod" : "eigen-ldlt"; }

} // namespace facsmap
