#pragma once
/// @file
/// A symmetric positive definite sparse system factored once and solved many times (docs/METHOD.md section 2:
/// factor A^T A once per target, then every AU and every coordinate is a back-substitution).

#include <Eigen/Core>
#include <Eigen/Sparse>

#include <memory>
#include <string>

namespace facsmap {

/// Which factorisation backs a PrefactoredSolver. Automatic is CHOLMOD where facsmap was built with it, else Eigen.
/// (With Debian's reference BLAS, Eigen's SimplicialLDLT is the faster of the two on 10k-vertex templates: see the
/// `facsmap bench transfer` figures.)
enum class SolverBackend { Automatic, Cholmod, EigenLdlt };

/// Cholesky / LDL^T of a symmetric positive definite matrix, computed in the constructor.
/// Backend: CHOLMOD (supernodal LL^T through Eigen's CholmodSupport) when facsmap was built with it,
/// otherwise Eigen's SimplicialLDLT; both with a fill-reducing ordering.
class PrefactoredSolver {
  public:
    /// Factors `matrix` (only its lower triangle is read; it must be square, finite, symmetric positive definite).
    /// @throws SolverError when the matrix is not square, has a non-finite entry, or is not positive definite;
    ///         InvalidInput when SolverBackend::Cholmod is asked for in a build without CHOLMOD.
    explicit PrefactoredSolver(const Eigen::SparseMatrix<double>& matrix,
                               SolverBackend backend = SolverBackend::Automatic);
    ~PrefactoredSolver();
    PrefactoredSolver(PrefactoredSolver&&) noexcept;
    PrefactoredSolver& operator=(PrefactoredSolver&&) noexcept;
    PrefactoredSolver(const PrefactoredSolver&) = delete;
    PrefactoredSolver& operator=(const PrefactoredSolver&) = delete;

    /// Solves A X = B for every column of `rhs` at once, on `threads` threads (0: the cores; the Eigen backend;
    /// the result does not depend on it). Thread-compatible (const) for the Eigen backend; the CHOLMOD backend
    /// serialises concurrent calls.
    /// @throws SolverError when `rhs` has the wrong number of rows or a non-finite entry, or the solve fails.
    Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs, unsigned threads = 0) const;

    /// Largest relative residual ||A x - b|| / ||b|| over the columns of a solve (0 for b = 0), on `threads` threads
    /// (0: the cores).
    /// @throws SolverError when the sizes of `solution` and `rhs` do not match the matrix and each other.
    double residual(const Eigen::MatrixXd& solution, const Eigen::MatrixXd& rhs, unsigned threads = 0) const;

    /// Largest over smallest pivot of D in L D L^T (Eigen backend; NaN for CHOLMOD, which does not expose them): an
    /// indicator of how near singular the matrix is. Near 1e14 the factorisation is refused (SolverError); above
    /// ~1e12 a solve loses most of its digits, and the transfer warns (facsmap/pipeline/result_checks.hpp).
    double pivotRatio() const noexcept { return pivotRatio_; }

    Eigen::Index size() const noexcept { return size_; }
    /// "cholmod" or "eigen-ldlt".
    std::string backend() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
    Eigen::SparseMatrix<double> matrix_;                // its lower triangle, factored
    Eigen::SparseMatrix<double, Eigen::RowMajor> full_; // all of it by rows, for residuals
    Eigen::Index size_ = 0;
    double pivotRatio_ = 0.0;
};

} // namespace facsmap
