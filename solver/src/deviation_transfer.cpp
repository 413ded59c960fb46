#include "facsmap/solver/deviation_transfer.hpp"

#include "facsmap/solver/error.hpp"

#include "parallel_for.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>

namespace facsmap {
namespace {

void checkPositions(const Positions& positions, std::size_t vertexCount, const std::string& what) {
    if (static_cast<std::size_t>(positions.rows()) != vertexCount) {
        throw InvalidInput(what + ": " + std::to_string(positions.rows()) + " vertices, expected " +
                           std::to_string(vertexCount));
    }
    if (!positions.allFinite()) {
        throw InvalidInput(what + ": non-finite coordinate");
    }
}

// The workers for `jobs` AU-sized jobs: the requested count (0: the cores), at most one a job. Per-worker scratch is
// sized by it.
unsigned workerCount(unsigned requested, std::size_t jobs) {
    const std::size_t count = requested != 0 ? requested : detail::coreCount();
    return static_cast<unsigned>(std::min<std::size_t>(count, std::max<std::size_t>(jobs, 1)));
}

// One pass of 1-ring averaging as a sparse row-stochastic matrix: (S T)_i = (T_i + sum_j T_j) / (m + 1).
Eigen::SparseMatrix<double, Eigen::RowMajor> averagingMatrix(const OneRings& rings) {
    std::vector<Eigen::Triplet<double>> entries;
    for (std::size_t i = 0; i < rings.vertexCount(); ++i) {
        const auto ring = rings.neighbours(i);
        const double w = 1.0 / static_cast<double>(ring.size() + 1);
        entries.emplace_back(i, i, w);
        for (std::uint32_t j : ring) entries.emplace_back(i, j, w);
    }
    const auto n = static_cast<Eigen::Index>(rings.vertexCount());
    Eigen::SparseMatrix<double, Eigen::RowMajor> s(n, n);
    s.setFromTriplets(entries.begin(), entries.end());
    return s;
}

// out = S in for an n x 9 row-major block: the same sums in the same order as Eigen's sparse x dense product
// (bit-identical), with the 9 columns fixed at compile time so they stay in registers.
// It is the largest per-AU cost (20 passes), so x86-64 builds also carry an AVX2 clone, picked at load time where
// the CPU has it. AVX2 without FMA: the compiler cannot contract a multiply-add, so both clones round alike and the
// result does not depend on the machine.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("avx2", "default")))
#endif
void smoothOnce(const Eigen::SparseMatrix<double, Eigen::RowMajor>& s, const double* in, double* out) {
    const int* outer = s.outerIndexPtr();
    const int* inner = s.innerIndexPtr();
    const double* value = s.valuePtr();
    for (Eigen::Index i = 0; i < s.rows(); ++i) {
        double sum[9] = {};
        for (int k = outer[i]; k < outer[i + 1]; ++k) {
            const double* row = in + static_cast<std::ptrdiff_t>(inner[k]) * 9;
            const double v = value[k];
            for (int c = 0; c < 9; ++c) sum[c] += v * row[c];
        }
        for (int c = 0; c < 9; ++c) out[i * 9 + c] = sum[c];
    }
}

// T of every vertex for one shape, smoothed `passes` times, into `table` (n x 9); `partner` is scratch of the same
// size. The passes ping-pong between the two; an odd count ends with a copy back.
void smoothedTransforms(const TransferSource& source, int passes, const Positions& shape, double* table, double* partner) {
    const std::size_t entries = 9 * static_cast<std::size_t>(source.neutral().rows());
    source.basis().transformsInto(shape, std::span<double>(table, entries));
    double* current = table;
    double* next = partner;
    for (int pass = 0; pass < passes; ++pass) {
        smoothOnce(source.ringAveraging(), current, next);
        std::swap(current, next);
    }
    if (current != table) {
        std::copy(current, current + entries, table);
    }
}

} // namespace

std::vector<std::uint32_t> stillVertices(const Positions& sourceNeutral, std::span<const Positions> sourceShapes,
                                         double relativeTolerance) {
    const auto n = static_cast<std::size_t>(sourceNeutral.rows());
    checkPositions(sourceNeutral, n, "stillVertices: source neutral");
    Eigen::VectorXd largest = Eigen::VectorXd::Zero(sourceNeutral.rows());
    for (std::size_t k = 0; k < sourceShapes.size(); ++k) {
        checkPositions(sourceShapes[k], n, "stillVertices: source shape " + std::to_string(k));
        largest = largest.cwiseMax((sourceShapes[k] - sourceNeutral).rowwise().norm());
    }
    const double threshold = relativeTolerance * (largest.size() > 0 ? largest.maxCoeff() : 0.0);
    std::vector<std::uint32_t> still;
    for (std::size_t i = 0; i < n; ++i) {
        if (largest[static_cast<Eigen::Index>(i)] <= threshold) {
            still.push_back(static_cast<std::uint32_t>(i));
        }
    }
    return still;
}

TransferSource::TransferSource(const Positions& sourceNeutral, std::span<const Triangle> triangles,
                               const OneRingOptions& options)
    : neutral_(sourceNeutral), rings_(static_cast<std::size_t>(sourceNeutral.rows()), triangles),
      basis_(rings_, sourceNeutral, triangles, options), laplacian_(cotangentLaplacian(sourceNeutral, triangles)),
      averaging_(averagingMatrix(rings_)) {}

SourceTransforms::SourceTransforms(const TransferSource& source, std::span<const Positions> sourceShapes,
                                   int smoothingPasses, unsigned threads)
    : vertexCount_(static_cast<std::size_t>(source.neutral().rows())), smoothingPasses_(smoothingPasses),
      tables_(sourceShapes.size()) {
    if (smoothingPasses < 0) {
        throw InvalidInput("SourceTransforms: negative smoothing passes");
    }
    for (std::size_t k = 0; k < sourceShapes.size(); ++k) {
        checkPositions(sourceShapes[k], vertexCount_, "SourceTransforms: source shape " + std::to_string(k));
    }
    const unsigned workers = workerCount(threads, sourceShapes.size());
    std::vector<std::vector<double>> partners(workers, std::vector<double>(smoothingPasses > 0 ? 9 * vertexCount_ : 0));
    detail::parallelForStrided(sourceShapes.size(), workers, [&](unsigned worker, std::size_t k) {
        tables_[k].resize(9 * vertexCount_);
        smoothedTransforms(source, smoothingPasses, sourceShapes[k], tables_[k].data(),
                           partners[worker].data());
    });
}

struct DeviationTransfer::System {
    std::size_t n = 0;
    std::vector<Triangle> triangles;
    DeviationTransferOptions options;
    Positions neutral;            // v^t
    OneRings rings;               // target 1-rings (must equal the source's: same template topology)
    std::vector<double> weights;  // w_ij per directed ring edge, in ring order
    Positions targetEdges;        // e^t_ij per directed ring edge
    Positions targetEdgesInSource; // M^-1 e^t_ij
    Eigen::SparseMatrix<double> laplacian; // L_t
    Positions targetDelta;        // L_t v^t
    Positions targetDeltaInSource; // M^-1 L_t v^t
    Eigen::Matrix3d toTarget;
    Eigen::Matrix3d toSource;
    std::unique_ptr<PrefactoredSolver> solver;

    // The edge term's part of A^T b for one shape's per-edge targets r.
    Positions edgeRightHandSide(const Positions& edgeTargets) const {
        Positions b = Positions::Zero(static_cast<Eigen::Index>(n), 3);
        const auto& offsets = rings.offsets();
        const auto& flat = rings.flatNeighbours();
        for (std::size_t i = 0; i < n; ++i) {
            for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
                const Eigen::RowVector3d r = weights[e] * edgeTargets.row(e);
                b.row(static_cast<Eigen::Index>(i)) += r;
                b.row(flat[e]) -= r;
            }
        }
        return b;
    }
};

DeviationTransfer::DeviationTransfer(const Positions& targetNeutral, std::span<const Triangle> triangles,
                                     std::span<const std::uint32_t> anchors, const DeviationTransferOptions& options)
    : system_(std::make_unique<System>()) {
    System& s = *system_;
    s.n = static_cast<std::size_t>(targetNeutral.rows());
    checkPositions(targetNeutral, s.n, "DeviationTransfer: target neutral");
    s.triangles.assign(triangles.begin(), triangles.end());
    s.options = options;
    s.neutral = targetNeutral;
    s.rings = OneRings(s.n, triangles);
    if (!options.sourceToTarget.allFinite() || std::abs(options.sourceToTarget.determinant()) < 1e-300) {
        throw InvalidInput("DeviationTransfer: sourceToTarget is singular or non-finite");
    }
    s.toTarget = options.sourceToTarget;
    s.toSource = options.sourceToTarget.inverse();
    for (std::uint32_t a : anchors) {
        if (a >= s.n) {
            throw InvalidInput("DeviationTransfer: anchor " + std::to_string(a) + " out of range (" +
                               std::to_string(s.n) + " vertices)");
        }
    }

    // The target's cotangent Laplacian serves the curvature-normal term and cotangent edge weights only; the
    // defaults use neither, and building it is a sizeable part of the per-target setup.
    if (options.normalWeight > 0.0 || options.edgeWeighting == EdgeWeighting::Cotangent) {
        s.laplacian = cotangentLaplacian(targetNeutral, triangles);
        s.targetDelta = s.laplacian * targetNeutral;
        s.targetDeltaInSource = s.targetDelta * s.toSource.transpose();
    }

    const auto& offsets = s.rings.offsets();
    const auto& flat = s.rings.flatNeighbours();
    const std::size_t edges = flat.size();
    s.weights.resize(edges);
    s.targetEdges.resize(static_cast<Eigen::Index>(edges), 3);
    std::vector<Eigen::Triplet<double>> entries;
    entries.reserve(edges * 4 + anchors.size());
    for (std::size_t i = 0; i < s.n; ++i) {
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            const std::uint32_t j = flat[e];
            s.targetEdges.row(e) = targetNeutral.row(static_cast<Eigen::Index>(i)) - targetNeutral.row(j);
            // Positive cotangent weights: the target's own discretisation, clamped so obtuse pairs never
            // turn the edge term indefinite.
            double w = 1.0;
            if (options.edgeWeighting == EdgeWeighting::Cotangent) {
                w = std::max(-s.laplacian.coeff(static_cast<Eigen::Index>(i), j), 0.05);
            }
            s.weights[e] = w;
            entries.emplace_back(i, i, w);
            entries.emplace_back(j, j, w);
            entries.emplace_back(i, j, -w);
            entries.emplace_back(j, i, -w);
        }
    }
    s.targetEdgesInSource = s.targetEdges * s.toSource.transpose();
    for (std::uint32_t a : anchors) {
        entries.emplace_back(a, a, options.anchorWeight);
    }

    const auto size = static_cast<Eigen::Index>(s.n);
    Eigen::SparseMatrix<double> matrix(size, size);
    matrix.setFromTriplets(entries.begin(), entries.end());
    if (options.normalWeight > 0.0) {
        const Eigen::SparseMatrix<double> bilaplacian = s.laplacian.transpose() * s.laplacian;
        matrix += options.normalWeight * bilaplacian;
    }
    s.solver = std::make_unique<PrefactoredSolver>(matrix, options.solverBackend);
}

DeviationTransfer::~DeviationTransfer() = default;
DeviationTransfer::DeviationTransfer(DeviationTransfer&&) noexcept = default;
DeviationTransfer& DeviationTransfer::operator=(DeviationTransfer&&) noexcept = default;

const PrefactoredSolver& DeviationTransfer::solver() const { return *system_->solver; }
std::size_t DeviationTransfer::vertexCount() const noexcept { return system_->n; }
const std::vector<Triangle>& DeviationTransfer::triangles() const noexcept { return system_->triangles; }

TransferResult DeviationTransfer::transfer(const Positions& sourceNeutral, std::span<const Positions> sourceShapes) const {
    checkPositions(sourceNeutral, system_->n, "DeviationTransfer::transfer: source neutral");
    const TransferSource source(sourceNeutral, system_->triangles, system_->options.oneRing);
    return transfer(source, sourceShapes);
}

TransferResult DeviationTransfer::transfer(const TransferSource& source, std::span<const Positions> sourceShapes) const {
    return run(source, nullptr, sourceShapes);
}

TransferResult DeviationTransfer::transfer(const TransferSource& source, const SourceTransforms& transforms,
                                           std::span<const Positions> sourceShapes) const {
    if (transforms.shapeCount() != sourceShapes.size() || transforms.vertexCount() != system_->n ||
        transforms.smoothingPasses() != system_->options.transformSmoothing) {
        throw InvalidInput("DeviationTransfer::transfer: the prepared source transforms are of " +
                           std::to_string(transforms.shapeCount()) + " shapes, " +
                           std::to_string(transforms.vertexCount()) + " vertices and " +
                           std::to_string(transforms.smoothingPasses()) + " smoothing passes; the call has " +
                           std::to_string(sourceShapes.size()) + ", " + std::to_string(system_->n) + " and " +
                           std::to_string(system_->options.transformSmoothing));
    }
    return run(source, &transforms, sourceShapes);
}

TransferResult DeviationTransfer::run(const TransferSource& source, const SourceTransforms* transforms,
                                      std::span<const Positions> sourceShapes) const {
    const System& s = *system_;
    checkPositions(source.neutral(), s.n, "DeviationTransfer::transfer: source neutral");
    if (source.rings().offsets() != s.rings.offsets() || source.rings().flatNeighbours() != s.rings.flatNeighbours()) {
        throw InvalidInput("DeviationTransfer::transfer: source and target template topologies differ");
    }
    const std::size_t shapes = sourceShapes.size();
    for (std::size_t k = 0; k < shapes; ++k) {
        checkPositions(sourceShapes[k], s.n, "DeviationTransfer::transfer: source shape " + std::to_string(k));
    }
    TransferResult result;
    if (shapes == 0) {
        return result;
    }
    const bool residual = s.options.mode == TransferMode::Residual;
    const auto& offsets = s.rings.offsets();
    const auto& flat = s.rings.flatNeighbours();
    const Positions& v = source.neutral();
    const Eigen::Matrix3d& M = s.toTarget;
    const auto size = static_cast<Eigen::Index>(s.n);
    const bool normalTerm = s.options.normalWeight != 0.0;

    // Written with T = I + Delta, the edge target M (T local + carried) - e^t is exactly
    //   r_ij = M (Delta_i lever_ij + (u_i - u_j)),   u = source shape - source neutral,
    // where lever_ij = M^-1 e^t_ij - e_ij (Plain: M^-1 e^t_ij and no u term) does not depend on the AU. The
    // expanded form only cancels terms that are equal in exact arithmetic, and it is zero wherever the source ring
    // did not move, without a cancellation of nearly equal vectors. The normal term is the same with delta for e.
    Positions lever(static_cast<Eigen::Index>(flat.size()), 3);
    for (std::size_t i = 0; i < s.n; ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            lever.row(e) = s.targetEdgesInSource.row(e);
            if (residual) lever.row(e) -= v.row(row) - v.row(flat[e]);
        }
    }
    Positions normalLever;
    if (normalTerm) {
        normalLever = s.targetDeltaInSource;
        if (residual) normalLever -= source.laplacian() * v;
    }

    Eigen::MatrixXd rhs(size, static_cast<Eigen::Index>(3 * shapes));
    // The curvature-normal term's part of A^T b, kept apart: the edge-length refinement changes the edge targets only.
    Eigen::MatrixXd normalPart(normalTerm ? size : 0, static_cast<Eigen::Index>(3 * shapes));
    const unsigned threads = workerCount(s.options.threads, shapes);
    // Per worker: the AU's 3x3 transforms as an n x 9 row-major block (column-major 3x3 per row) and its smoothing
    // partner, reused from AU to AU so they stay in cache and are not faulted in again per AU.
    using Block = Eigen::Matrix<double, Eigen::Dynamic, 9, Eigen::RowMajor>;
    const bool prepared = transforms != nullptr;
    std::vector<Block> tables(prepared ? 0 : threads, Block(size, 9));
    std::vector<Block> partners(!prepared && s.options.transformSmoothing > 0 ? threads : 0, Block(size, 9));
    std::vector<Positions> sums(threads, Positions(size, 3));
    detail::parallelForStrided(shapes, threads, [&](unsigned worker, std::size_t k) {
        const double* table = nullptr;
        if (prepared) {
            table = transforms->table(k).data();
        } else {
            smoothedTransforms(source, s.options.transformSmoothing, sourceShapes[k], tables[worker].data(),
                               partners.empty() ? nullptr : partners[worker].data());
            table = tables[worker].data();
        }
        const Positions& deformed = sourceShapes[k];
        Positions& b = sums[worker];
        b.setZero();
        Positions normalTargets(normalTerm ? size : 0, 3);
        const Positions deformedDelta = normalTerm && residual ? Positions(source.laplacian() * (deformed - v)) : Positions();
        // Every edge target carries the factor M, so the sums are taken without it and M is applied once per
        // vertex at the end. Plain scalars: this loop runs per AU over every ring edge.
        const double* vp = v.data();
        const double* xp = deformed.data();
        const double* lp = lever.data();
        double* bp = b.data();
        for (std::size_t i = 0; i < s.n; ++i) {
            const double* t = table + 9 * i;
            const double delta[9] = {t[0] - 1.0, t[1], t[2], t[3], t[4] - 1.0, t[5], t[6], t[7], t[8] - 1.0};
            const double ui[3] = {xp[3 * i] - vp[3 * i], xp[3 * i + 1] - vp[3 * i + 1], xp[3 * i + 2] - vp[3 * i + 2]};
            for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
                const std::size_t j = flat[e];
                const double* l = lp + 3 * static_cast<std::size_t>(e);
                double r[3];
                for (int c = 0; c < 3; ++c) r[c] = delta[c] * l[0] + delta[3 + c] * l[1] + delta[6 + c] * l[2];
                if (residual) {
                    for (int c = 0; c < 3; ++c) r[c] += ui[c] - (xp[3 * j + c] - vp[3 * j + c]);
                }
                const double w = s.weights[e];
                for (int c = 0; c < 3; ++c) {
                    bp[3 * i + c] += w * r[c];
                    bp[3 * j + c] -= w * r[c];
                }
            }
            if (normalTerm) {
                const auto row = static_cast<Eigen::Index>(i);
                Eigen::Vector3d local = Eigen::Map<const Eigen::Matrix3d>(delta) * normalLever.row(row).transpose();
                if (residual) local += deformedDelta.row(row).transpose();
                normalTargets.row(row) = (M * local).transpose();
            }
        }
        if (!M.isIdentity(0.0)) {
            b = b * M.transpose();
        }
        if (normalTerm) {
            normalPart.middleCols(static_cast<Eigen::Index>(3 * k), 3) =
                s.options.normalWeight * (s.laplacian.transpose() * normalTargets);
        }
        rhs.middleCols(static_cast<Eigen::Index>(3 * k), 3) = b;
    });
    if (normalTerm) {
        rhs += normalPart;
    }
    Eigen::MatrixXd solution = s.solver->solve(rhs);

    for (int iteration = 0; iteration < s.options.edgeLengthIterations; ++iteration) {
        // Local step: every ring edge keeps the direction the current solution gives it and takes the length the
        // source strain asks for, |e^t| |e~| / |e|; global step: the same factorised system.
        Eigen::MatrixXd refined(size, rhs.cols());
        detail::parallelForStrided(shapes, threads, [&](unsigned, std::size_t k) {
            const Positions& deformed = sourceShapes[k];
            const Positions displacement = solution.middleCols(static_cast<Eigen::Index>(3 * k), 3);
            const Positions x = s.neutral + displacement;
            Positions edgeTargets(static_cast<Eigen::Index>(flat.size()), 3);
            for (std::size_t i = 0; i < s.n; ++i) {
                const auto row = static_cast<Eigen::Index>(i);
                for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
                    const std::uint32_t j = flat[e];
                    const double before = (v.row(row) - v.row(j)).norm();
                    const double after = (deformed.row(row) - deformed.row(j)).norm();
                    const double length = s.targetEdges.row(e).norm() * (before > 0.0 ? after / before : 1.0);
                    Eigen::RowVector3d direction = x.row(row) - x.row(j);
                    const double current = direction.norm();
                    direction = current > 0.0 ? Eigen::RowVector3d(direction / current) : Eigen::RowVector3d::Zero();
                    edgeTargets.row(e) = length * direction - s.targetEdges.row(e);
                }
            }
            refined.middleCols(static_cast<Eigen::Index>(3 * k), 3) = s.edgeRightHandSide(edgeTargets);
        });
        rhs = normalTerm ? Eigen::MatrixXd(refined + normalPart) : refined;
        solution = s.solver->solve(rhs);
    }
    result.solveResidual = s.solver->residual(solution, rhs);
    result.displacements.reserve(shapes);
    for (std::size_t k = 0; k < shapes; ++k) {
        result.displacements.emplace_back(solution.middleCols(static_cast<Eigen::Index>(3 * k), 3));
    }
    return result;
}

} // namespace facsmap
