#pragma once
/// @file
/// CHOLMOD behind an interface without its types. cholmod_backend.cpp is the one place of facsmap that tests
/// FACSMAP_HAVE_CHOLMOD: every other file, in numerics or above it, asks haveCholmod() and uses the solvers of
/// numerics, so only facsmap_numerics links CHOLMOD. Private to numerics.

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <array>
#include <memory>
#include <optional>
#include <vector>

namespace facsmap::detail {

/// Whether this build has CHOLMOD. Without it every other function here throws InvalidInput.
bool haveCholmod() noexcept;

/// How CholmodLlt orders and amalgamates: CHOLMOD's defaults for whatever is not set.
struct CholmodSettings {
    /// Keep the matrix's own order (one method, CHOLMOD_NATURAL, postordered): for matrices that come
    /// fill-reduced already. Otherwise CHOLMOD picks its ordering.
    bool naturalOrdering = false;
    std::optional<std::array<std::size_t, 3>> nrelax; ///< supernode amalgamation: column counts
    std::optional<std::array<double, 3>> zrelax;      ///< supernode amalgamation: shares of explicit zeros allowed
    bool quiet = false;                               ///< nothing on stderr (errors still come back as results)
};

/// CHOLMOD's supernodal LL^T (through Eigen's CholmodSupport) of the lower triangle of a symmetric positive definite
/// matrix. Not thread-safe: CHOLMOD keeps its workspace in the object, solves included.
class CholmodLlt {
  public:
    /// @throws InvalidInput in a build without CHOLMOD.
    explicit CholmodLlt(const CholmodSettings& settings);
    ~CholmodLlt();
    CholmodLlt(CholmodLlt&&) noexcept;
    CholmodLlt& operator=(CholmodLlt&&) noexcept;
    CholmodLlt(const CholmodLlt&) = delete;
    CholmodLlt& operator=(const CholmodLlt&) = delete;

    /// Each returns whether CHOLMOD succeeded. compute() is analyse() then factorise(), as Eigen's compute().
    bool analyse(const Eigen::SparseMatrix<double>& lower);
    bool factorise(const Eigen::SparseMatrix<double>& lower);
    bool compute(const Eigen::SparseMatrix<double>& lower);
    bool solve(const Eigen::MatrixXd& rhs, Eigen::MatrixXd& x) const;

    double factorNonzeros() const; ///< CHOLMOD's lnz of the last factorisation
    double factorFlops() const;    ///< CHOLMOD's flop count of the last factorisation

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// CHOLMOD's nested dissection (METIS with its fixed default seed, so deterministic) of the symmetric graph whose
/// lower triangle is `lowerGraph`: perm[k] is the node at position k.
/// @throws InvalidInput in a build without CHOLMOD; SolverError when CHOLMOD's analysis fails.
std::vector<int> cholmodNestedDissection(const Eigen::SparseMatrix<double>& lowerGraph);

} // namespace facsmap::detail
