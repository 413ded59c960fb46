#include "facsmap/numerics/factor_cache.hpp"

#include <algorithm>

namespace facsmap {
namespace {

// Both compressed (factor() compresses a copy of an uncompressed candidate; the kept one always is).
bool sameMatrix(const Eigen::SparseMatrix<double>& kept, const Eigen::SparseMatrix<double>& matrix) {
    if (kept.rows() != matrix.rows() || kept.cols() != matrix.cols() || kept.nonZeros() != matrix.nonZeros()) {
        return false;
    }
    const auto outer = static_cast<std::size_t>(kept.outerSize()) + 1;
    const auto nonZeros = static_cast<std::size_t>(kept.nonZeros());
    return std::equal(kept.outerIndexPtr(), kept.outerIndexPtr() + outer, matrix.outerIndexPtr()) &&
           std::equal(kept.innerIndexPtr(), kept.innerIndexPtr() + nonZeros, matrix.innerIndexPtr()) &&
           std::equal(kept.valuePtr(), kept.valuePtr() + nonZeros, matrix.valuePtr());
}

} // namespace

std::shared_ptr<const PrefactoredSolver> FactorCache::factor(const Eigen::SparseMatrix<double>& matrix,
                                                             SolverBackend backend) {
    Eigen::SparseMatrix<double> compressed;
    const Eigen::SparseMatrix<double>* candidate = &matrix;
    if (!matrix.isCompressed()) {
        compressed = matrix;
        compressed.makeCompressed();
        candidate = &compressed;
    }
    if (solver_ && backend_ == backend && sameMatrix(matrix_, *candidate)) {
        ++shared_;
        return solver_;
    }
    auto solver = std::make_shared<const PrefactoredSolver>(*candidate, backend);
    matrix_ = *candidate;
    backend_ = backend;
    solver_ = std::move(solver);
    ++built_;
    return solver_;
}

} // namespace facsmap
