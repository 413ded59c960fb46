#pragma once
/// @file
/// A symmetric positive definite solver for a sequence of matrices of one sparsity pattern (the normal matrices of
/// nonrigid ICP): the symbolic analysis happens once, then each matrix is only factored numerically. The matrices
/// come in a fill-reducing order already (fillReducingOrder of their graph), which the solver keeps as given.
/// Backend: CHOLMOD's supernodal LL^T where facsmap was built with it, else Eigen's SimplicialLDLT.
/// Shared with registration, not installed.

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <memory>
#include <utility>
#include <vector>

namespace facsmap::detail {

/// A fill-reducing order of the symmetric graph whose lower triangle (diagonal included) is `lowerGraph`:
/// CHOLMOD's nested dissection (deterministic: METIS with its fixed seed) where facsmap has CHOLMOD, else Eigen's
/// AMD. Returns the position of each node in the new order.
/// @throws SolverError when CHOLMOD's analysis fails.
std::vector<int> fillReducingOrder(const Eigen::SparseMatrix<double>& lowerGraph);

class FixedPatternSolver {
  public:
    FixedPatternSolver();
    ~FixedPatternSolver();
    FixedPatternSolver(FixedPatternSolver&&) noexcept;
    FixedPatternSolver& operator=(FixedPatternSolver&&) noexcept;
    FixedPatternSolver(const FixedPatternSolver&) = delete;
    FixedPatternSolver& operator=(const FixedPatternSolver&) = delete;

    /// The symbolic analysis of the pattern of `matrix` (its lower triangle is read), once.
    /// @throws SolverError when it fails.
    void analyse(const Eigen::SparseMatrix<double>& matrix);
    /// The numeric factorisation of `matrix`, whose pattern is the analysed one.
    /// @throws SolverError when it fails (the matrix is not positive definite).
    void factorise(const Eigen::SparseMatrix<double>& matrix);
    /// Solves with the last factorisation, every column of `rhs` at once.
    /// @throws SolverError when the solve fails or gives a non-finite value.
    Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs);

    /// Nonzeros of the factor and floating-point operations of one factorisation (0 where the backend does not say).
    std::pair<double, double> statistics() const;
    /// "cholmod-supernodal" or "eigen-simplicial-ldlt".
    static const char* name();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace facsmap::detail
