#pragma once
/// @file
/// One factorisation kept for the next equal matrix: many targets of one template in a batch build the same
/// transfer system (facsmap/transfer/transfer_cache.hpp). Equality is exact, entry by entry (pattern, values and
/// backend), never a hash, so what a hit returns is the factor a fresh PrefactoredSolver would have computed.

#include "facsmap/numerics/prefactored_solver.hpp"

#include <Eigen/Sparse>

#include <cstddef>
#include <memory>

namespace facsmap {

/// Keeps the last factorisation only (a batch has one template; one bounds the memory). Not thread-safe.
class FactorCache {
  public:
    /// The factorisation of `matrix`: the kept one when `matrix` and `backend` equal its, otherwise a new one,
    /// which is kept instead.
    /// @throws SolverError as PrefactoredSolver.
    std::shared_ptr<const PrefactoredSolver> factor(const Eigen::SparseMatrix<double>& matrix, SolverBackend backend);

    std::size_t built() const noexcept { return built_; }
    std::size_t shared() const noexcept { return shared_; }

  private:
    Eigen::SparseMatrix<double> matrix_; // compressed copy of the kept factor's matrix
    SolverBackend backend_ = SolverBackend::Automatic;
    std::shared_ptr<const PrefactoredSolver> solver_;
    std::size_t built_ = 0;
    std::size_t shared_ = 0;
};

} // namespace facsmap
