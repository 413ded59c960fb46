#include "facsmap/numerics/detail/fixed_pattern_solver.hpp"

#include "cholmod_backend.hpp"

#include "facsmap/core/error.hpp"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>

#include <optional>
#include <string>

namespace facsmap::detail {

std::vector<int> fillReducingOrder(const Eigen::SparseMatrix<double>& lowerGraph) {
    const auto n = static_cast<std::size_t>(lowerGraph.rows());
    std::vector<int> position(n);
    if (haveCholmod()) {
        const std::vector<int> perm = cholmodNestedDissection(lowerGraph);
        for (std::size_t k = 0; k < n; ++k) {
            position[static_cast<std::size_t>(perm[k])] = static_cast<int>(k);
        }
        return position;
    }
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
    Eigen::AMDOrdering<int> amd;
    amd(lowerGraph.selfadjointView<Eigen::Lower>(), perm);
    for (std::size_t k = 0; k < n; ++k) {
        position[static_cast<std::size_t>(perm.indices()[static_cast<Eigen::Index>(k)])] = static_cast<int>(k);
    }
    return position;
}

namespace {

// The order is the caller's (fillReducingOrder); supernodes as large as pays. The factor of the ICT skin (45k
// unknowns in 4x4 blocks) took 236-274 ms with CHOLMOD's default amalgamation (4, 16, 48; 0.8, 0.1, 0.05) and
// 161-200 ms with these, over three runs each; larger still (24, 96, 192) was slower.
CholmodSettings fixedPatternSettings() {
    CholmodSettings settings;
    settings.naturalOrdering = true;
    settings.nrelax = std::array<std::size_t, 3>{16, 64, 128};
    settings.zrelax = std::array<double, 3>{0.8, 0.3, 0.1};
    return settings;
}

void check(bool ok, const char* what) {
    if (!ok) {
        throw SolverError(std::string("FixedPatternSolver: sparse ") + what +
                          " failed (the matrix is not positive definite)");
    }
}

} // namespace

struct FixedPatternSolver::Impl {
    std::optional<CholmodLlt> cholmod; // where the build has it
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::NaturalOrdering<int>> ldlt;
};

FixedPatternSolver::FixedPatternSolver() : impl_(std::make_unique<Impl>()) {
    if (haveCholmod()) {
        impl_->cholmod.emplace(fixedPatternSettings());
    }
}

FixedPatternSolver::~FixedPatternSolver() = default;
FixedPatternSolver::FixedPatternSolver(FixedPatternSolver&&) noexcept = default;
FixedPatternSolver& FixedPatternSolver::operator=(FixedPatternSolver&&) noexcept = default;

void FixedPatternSolver::analyse(const Eigen::SparseMatrix<double>& matrix) {
    if (impl_->cholmod) {
        check(impl_->cholmod->analyse(matrix), "analysis");
        return;
    }
    impl_->ldlt.analyzePattern(matrix);
    check(impl_->ldlt.info() == Eigen::Success, "analysis");
}

void FixedPatternSolver::factorise(const Eigen::SparseMatrix<double>& matrix) {
    if (impl_->cholmod) {
        check(impl_->cholmod->factorise(matrix), "factorisation");
        return;
    }
    impl_->ldlt.factorize(matrix);
    check(impl_->ldlt.info() == Eigen::Success, "factorisation");
}

Eigen::MatrixXd FixedPatternSolver::solve(const Eigen::MatrixXd& rhs) {
    Eigen::MatrixXd x;
    if (impl_->cholmod) {
        check(impl_->cholmod->solve(rhs, x), "solve");
    } else {
        x = impl_->ldlt.solve(rhs);
        check(impl_->ldlt.info() == Eigen::Success, "solve");
    }
    if (!x.allFinite()) {
        throw SolverError("FixedPatternSolver: the solve produced non-finite values");
    }
    return x;
}

std::pair<double, double> FixedPatternSolver::statistics() const {
    if (impl_->cholmod) {
        return {impl_->cholmod->factorNonzeros(), impl_->cholmod->factorFlops()};
    }
    return {static_cast<double>(impl_->ldlt.matrixL().nestedExpression().nonZeros()), 0.0};
}

const char* FixedPatternSolver::name() { return haveCholmod() ? "cholmod-supernodal" : "eigen-simplicial-ldlt"; }

} // namespace facsmap::detail
