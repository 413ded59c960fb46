#include "cholmod_backend.hpp"

#include "facsmap/core/error.hpp"

#include <utility>

// The one test of FACSMAP_HAVE_CHOLMOD in facsmap: CHOLMOD through Eigen's CholmodSupport, or stubs that throw.
#ifdef FACSMAP_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>

namespace facsmap::detail {

bool haveCholmod() noexcept { return true; }

struct CholmodLlt::Impl {
    Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt;
};

CholmodLlt::CholmodLlt(const CholmodSettings& settings) : impl_(std::make_unique<Impl>()) {
    cholmod_common& c = impl_->llt.cholmod();
    if (settings.naturalOrdering) {
        c.nmethods = 1;
        c.method[0].ordering = CHOLMOD_NATURAL;
        c.postorder = 1; // supernodes from the elimination tree; a relabelling, no extra fill
    }
    if (settings.nrelax) {
        for (std::size_t k = 0; k < 3; ++k) c.nrelax[k] = (*settings.nrelax)[k];
    }
    if (settings.zrelax) {
        for (std::size_t k = 0; k < 3; ++k) c.zrelax[k] = (*settings.zrelax)[k];
    }
    if (settings.quiet) {
        c.print = 0;
    }
}

bool CholmodLlt::analyse(const Eigen::SparseMatrix<double>& lower) {
    impl_->llt.analyzePattern(lower);
    return impl_->llt.info() == Eigen::Success;
}

bool CholmodLlt::factorise(const Eigen::SparseMatrix<double>& lower) {
    impl_->llt.factorize(lower);
    return impl_->llt.info() == Eigen::Success;
}

bool CholmodLlt::compute(const Eigen::SparseMatrix<double>& lower) {
    impl_->llt.compute(lower);
    return impl_->llt.info() == Eigen::Success;
}

bool CholmodLlt::solve(const Eigen::MatrixXd& rhs, Eigen::MatrixXd& x) const {
    x = impl_->llt.solve(rhs);
    return impl_->llt.info() == Eigen::Success;
}

double CholmodLlt::factorNonzeros() const { return impl_->llt.cholmod().lnz; }
double CholmodLlt::factorFlops() const { return impl_->llt.cholmod().fl; }

std::vector<int> cholmodNestedDissection(const Eigen::SparseMatrix<double>& lowerGraph) {
    struct Common {
        cholmod_common c{};
        Common() { cholmod_start(&c); }
        ~Common() { cholmod_finish(&c); }
        Common(const Common&) = delete;
        Common& operator=(const Common&) = delete;
    } common;
    common.c.nmethods = 1;
    common.c.method[0].ordering = CHOLMOD_NESDIS; // deterministic: METIS runs with its fixed default seed
    common.c.postorder = 1;
    // A view of the compressed lower triangle, filled in here: Eigen's viewAsCholmod draws a GCC
    // -Wnull-dereference false positive.
    const auto n = static_cast<std::size_t>(lowerGraph.rows());
    cholmod_sparse view{};
    view.nrow = n;
    view.ncol = n;
    view.nzmax = static_cast<std::size_t>(lowerGraph.nonZeros());
    view.p = const_cast<int*>(lowerGraph.outerIndexPtr()); // CHOLMOD's analysis only reads the view
    view.i = const_cast<int*>(lowerGraph.innerIndexPtr());
    view.x = const_cast<double*>(lowerGraph.valuePtr());
    view.stype = -1;
    view.itype = CHOLMOD_INT;
    view.xtype = CHOLMOD_REAL;
    view.dtype = CHOLMOD_DOUBLE;
    view.sorted = 1;
    view.packed = 1;
    cholmod_factor* symbolic = cholmod_analyze(&view, &common.c);
    if (symbolic == nullptr) {
        throw SolverError("nested dissection: CHOLMOD's analysis of the graph failed");
    }
    const int* perm = static_cast<const int*>(symbolic->Perm);
    std::vector<int> order(perm, perm + n);
    cholmod_free_factor(&symbolic, &common.c);
    return order;
}

} // namespace facsmap::detail

#else

namespace facsmap::detail {

bool haveCholmod() noexcept { return false; }

namespace {
[[noreturn]] void noCholmod() { throw InvalidInput("this build has no CHOLMOD"); }
} // namespace

struct CholmodLlt::Impl {};

CholmodLlt::CholmodLlt(const CholmodSettings& /*settings*/) { noCholmod(); }
bool CholmodLlt::analyse(const Eigen::SparseMatrix<double>& /*lower*/) { noCholmod(); }
bool CholmodLlt::factorise(const Eigen::SparseMatrix<double>& /*lower*/) { noCholmod(); }
bool CholmodLlt::compute(const Eigen::SparseMatrix<double>& /*lower*/) { noCholmod(); }
bool CholmodLlt::solve(const Eigen::MatrixXd& /*rhs*/, Eigen::MatrixXd& /*x*/) const { noCholmod(); }
double CholmodLlt::factorNonzeros() const { noCholmod(); }
double CholmodLlt::factorFlops() const { noCholmod(); }
std::vector<int> cholmodNestedDissection(const Eigen::SparseMatrix<double>& /*lowerGraph*/) { noCholmod(); }

} // namespace facsmap::detail

#endif

namespace facsmap::detail {

CholmodLlt::~CholmodLlt() = default;
CholmodLlt::CholmodLlt(CholmodLlt&&) noexcept = default;
CholmodLlt& CholmodLlt::operator=(CholmodLlt&&) noexcept = default;

} // namespace facsmap::detail
