#include "facsmap/registration/nonrigid_registration.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/geometry/mesh_quality.hpp"
#include "facsmap/core/detail/parallel_for.hpp"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#ifdef FACSMAP_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include <Eigen/QR>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <queue>
#include <sstream>
#include <tuple>

namespace facsmap {

std::vector<bool> boundaryVerticesOf(std::span<const Triangle> triangles, std::size_t vertexCount) {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> all;
    all.reserve(triangles.size() * 3);
    for (const Triangle& t : triangles) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = t[static_cast<std::size_t>(k)];
            const std::uint32_t b = t[static_cast<std::size_t>((k + 1) % 3)];
            all.emplace_back(std::min(a, b), std::max(a, b));
        }
    }
    std::sort(all.begin(), all.end());
    std::vector<bool> boundary(vertexCount, false);
    for (std::size_t i = 0; i < all.size();) {
        std::size_t j = i;
        while (j < all.size() && all[j] == all[i]) {
            ++j;
        }
        if (j - i == 1 && all[i].second < vertexCount) {
            boundary[all[i].first] = true;
            boundary[all[i].second] = true;
        }
        i = j;
    }
    return boundary;
}

std::vector<std::pair<std::uint32_t, std::uint32_t>> edgesOf(std::span<const Triangle> triangles) {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    edges.reserve(triangles.size() * 3);
    for (const Triangle& t : triangles) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t a = t[static_cast<std::size_t>(k)];
            const std::uint32_t b = t[static_cast<std::size_t>((k + 1) % 3)];
            if (a != b) {
                edges.emplace_back(std::min(a, b), std::max(a, b));
            }
        }
    }
    std::sort(edges.begin(), edges.end());
    edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
    return edges;
}

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// Fill-reducing order of the template's vertices, from the vertex graph (n nodes) rather than the 4n x 4n
// matrix: every vertex is a dense 4x4 block, so ordering the blocks is as good as ordering the scalars and 16x
// cheaper. Measured on the ICT skin (11,248 vertices): CHOLMOD's default (AMD on the scalars) gave
// lnz 6.3e6 and 2.55e9 flops per factorisation; nested dissection of the vertex graph gives lnz 4.85e6 and
// 1.25e9 flops (factorisation 1.5-2x faster) in 0.08 s, where METIS on the scalar matrix takes 0.5 s.
// Returns the position of each vertex in the new order.
std::vector<int> blockOrder(const std::vector<std::pair<std::uint32_t, std::uint32_t>>& edges, std::size_t n) {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(n + edges.size());
    for (std::size_t i = 0; i < n; ++i) {
        triplets.emplace_back(static_cast<int>(i), static_cast<int>(i), 1.0);
    }
    for (const auto& [i, j] : edges) {
        triplets.emplace_back(static_cast<int>(j), static_cast<int>(i), 1.0); // lower triangle: row j > column i
    }
    SparseMatrix graph(static_cast<int>(n), static_cast<int>(n));
    graph.setFromTriplets(triplets.begin(), triplets.end());
    graph.makeCompressed();
    std::vector<int> position(n);
#ifdef FACSMAP_HAVE_CHOLMOD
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
    cholmod_sparse view{};
    view.nrow = n;
    view.ncol = n;
    view.nzmax = static_cast<std::size_t>(graph.nonZeros());
    view.p = graph.outerIndexPtr();
    view.i = graph.innerIndexPtr();
    view.x = graph.valuePtr();
    view.stype = -1;
    view.itype = CHOLMOD_INT;
    view.xtype = CHOLMOD_REAL;
    view.dtype = CHOLMOD_DOUBLE;
    view.sorted = 1;
    view.packed = 1;
    cholmod_factor* symbolic = cholmod_analyze(&view, &common.c);
    if (symbolic == nullptr) {
        throw SolverError("nonrigid registration: ordering the template's vertex graph failed");
    }
    const int* perm = static_cast<const int*>(symbolic->Perm);
    for (std::size_t k = 0; k < n; ++k) {
        position[static_cast<std::size_t>(perm[k])] = static_cast<int>(k);
    }
    cholmod_free_factor(&symbolic, &common.c);
#else
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
    Eigen::AMDOrdering<int> amd;
    amd(graph.selfadjointView<Eigen::Lower>(), perm);
    for (std::size_t k = 0; k < n; ++k) {
        position[static_cast<std::size_t>(perm.indices()[static_cast<Eigen::Index>(k)])] = static_cast<int>(k);
    }
#endif
    return position;
}

// Symmetric positive definite solver whose symbolic analysis happens once; numeric factorisation per call.
// The matrix comes already in fill-reducing order (blockOrder), so the solver keeps its order as given.
class SpdSolver {
  public:
    SpdSolver() {
#ifdef FACSMAP_HAVE_CHOLMOD
        cholmod_common& c = solver_.cholmod();
        c.nmethods = 1;
        c.method[0].ordering = CHOLMOD_NATURAL;
        c.postorder = 1; // supernodes from the elimination tree; a relabelling, no extra fill
        // Larger supernodes (relaxed amalgamation allows more explicit zeros): fewer, larger BLAS calls. The
        // factor of the ICT skin (45k unknowns in 4x4 blocks) took 236-274 ms with CHOLMOD's defaults (4, 16, 48;
        // 0.8, 0.1, 0.05) and 161-200 ms with these, over three runs each; larger still (24, 96, 192) was slower.
        c.nrelax[0] = 16;
        c.nrelax[1] = 64;
        c.nrelax[2] = 128;
        c.zrelax[0] = 0.8;
        c.zrelax[1] = 0.3;
        c.zrelax[2] = 0.1;
#endif
    }
    void analyse(const SparseMatrix& m) {
        solver_.analyzePattern(m);
        check("analysis");
    }
    void factorise(const SparseMatrix& m) {
        solver_.factorize(m);
        check("factorisation");
    }
    Eigen::MatrixXd solve(const Eigen::MatrixXd& rhs) {
        Eigen::MatrixXd x = solver_.solve(rhs);
        check("solve");
        if (!x.allFinite()) {
            throw SolverError("nonrigid registration: the solve produced non-finite values");
        }
        return x;
    }
    /// Nonzeros of the factor and floating-point operations of one factorisation (0 where not known).
    std::pair<double, double> statistics() {
#ifdef FACSMAP_HAVE_CHOLMOD
        return {solver_.cholmod().lnz, solver_.cholmod().fl};
#else
        return {static_cast<double>(solver_.matrixL().nestedExpression().nonZeros()), 0.0};
#endif
    }
    static const char* name() {
#ifdef FACSMAP_HAVE_CHOLMOD
        return "cholmod-supernodal";
#else
        return "eigen-simplicial-ldlt";
#endif
    }

  private:
    void check(const char* what) const {
        if (solver_.info() != Eigen::Success) {
            throw SolverError(std::string("nonrigid registration: sparse ") + what +
                              " failed (the normal matrix is not positive definite: is the template degenerate?)");
        }
    }
#ifdef FACSMAP_HAVE_CHOLMOD
    Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> solver_;
#else
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::NaturalOrdering<int>> solver_;
#endif
};

// Anderson acceleration (type II) of the fixed-point iteration x <- G(x) that an inner loop is: G = closest
// points, then the solve. Plain ICP steps shrink by a constant factor (about 0.85 per iteration on ICT, so each
// stage ran into its iteration cap); the extrapolation from the last few steps converges in far fewer. The
// caller checks each extrapolated x against the energy and falls back to the plain step (Yao et al.,
// "Quasi-Newton solver for robust non-rigid registration", CVPR 2020, do the same).
class AndersonAcceleration {
  public:
    explicit AndersonAcceleration(int depth) : depth_(std::max(0, depth)) {}
    void reset() {
        dF_.clear();
        dG_.clear();
        hasPrevious_ = false;
    }
    // Given the iterate x and its image g = G(x), replaces x with the next iterate: g itself, or an
    // extrapolation. Returns whether it extrapolated.
    bool step(Eigen::MatrixXd& x, const Eigen::MatrixXd& g) {
        if (depth_ == 0) {
            x = g;
            return false;
        }
        const Eigen::Map<const Eigen::VectorXd> gv(g.data(), g.size());
        const Eigen::VectorXd f = gv - Eigen::Map<const Eigen::VectorXd>(x.data(), x.size());
        if (hasPrevious_) {
            if (static_cast<int>(dF_.size()) == depth_) {
                dF_.erase(dF_.begin());
                dG_.erase(dG_.begin());
            }
            dF_.push_back(f - previousF_);
            dG_.push_back(gv - previousG_);
        }
        previousF_ = f;
        previousG_ = gv;
        hasPrevious_ = true;
        x = g;
        const auto m = static_cast<Eigen::Index>(dF_.size());
        if (m == 0) {
            return false;
        }
        // theta = argmin |f - dF theta|: normal equations of a few columns, scaled so the ridge is relative.
        Eigen::MatrixXd gram(m, m);
        Eigen::VectorXd right(m);
        for (Eigen::Index a = 0; a < m; ++a) {
            right[a] = dF_[static_cast<std::size_t>(a)].dot(f);
            for (Eigen::Index b = 0; b <= a; ++b) {
                gram(a, b) = gram(b, a) = dF_[static_cast<std::size_t>(a)].dot(dF_[static_cast<std::size_t>(b)]);
            }
        }
        gram.diagonal() *= 1.0 + 1e-10;
        const Eigen::VectorXd theta = gram.completeOrthogonalDecomposition().solve(right);
        if (!theta.allFinite()) {
            return false;
        }
        Eigen::Map<Eigen::VectorXd> xv(x.data(), x.size());
        for (Eigen::Index a = 0; a < m; ++a) {
            xv -= theta[a] * dG_[static_cast<std::size_t>(a)];
        }
        return true;
    }

  private:
    int depth_;
    std::vector<Eigen::VectorXd> dF_;
    std::vector<Eigen::VectorXd> dG_;
    Eigen::VectorXd previousF_;
    Eigen::VectorXd previousG_;
    bool hasPrevious_ = false;
};

// Vertices within `rings` edges of a seed vertex (a boundary, a landmark).
std::vector<bool> withinRings(const std::vector<bool>& seed,
                              const std::vector<std::pair<std::uint32_t, std::uint32_t>>& edges, int rings) {
    const std::size_t n = seed.size();
    std::vector<std::vector<std::uint32_t>> adjacency(n);
    for (const auto& [a, b] : edges) {
        adjacency[a].push_back(b);
        adjacency[b].push_back(a);
    }
    std::vector<int> depth(n, -1);
    std::queue<std::uint32_t> queue;
    for (std::size_t i = 0; i < n; ++i) {
        if (seed[i]) {
            depth[i] = 0;
            queue.push(static_cast<std::uint32_t>(i));
        }
    }
    while (!queue.empty()) {
        const std::uint32_t v = queue.front();
        queue.pop();
        if (depth[v] >= rings) {
            continue;
        }
        for (std::uint32_t w : adjacency[v]) {
            if (depth[w] < 0) {
                depth[w] = depth[v] + 1;
                queue.push(w);
            }
        }
    }
    std::vector<bool> near(n);
    for (std::size_t i = 0; i < n; ++i) {
        near[i] = depth[i] >= 0;
    }
    return near;
}

} // namespace

NonrigidResult nonrigidRegister(const Positions& templatePositions, std::span<const Triangle> templateTriangles,
                                const SurfaceQuery& target, std::span<const std::uint32_t> landmarkVertices,
                                const Positions& landmarkTargets, const NonrigidOptions& options, Progress* progress) {
    const auto n = static_cast<std::size_t>(templatePositions.rows());
    if (templateTriangles.empty() || n == 0) {
        throw InvalidInput("nonrigid registration: the template has no triangles");
    }
    if (!templatePositions.allFinite() || !landmarkTargets.allFinite()) {
        throw InvalidInput("nonrigid registration: a template position or landmark is not finite");
    }
    if (landmarkVertices.size() != static_cast<std::size_t>(landmarkTargets.rows())) {
        throw InvalidInput("nonrigid registration: landmark vertices and targets differ in number");
    }
    for (std::uint32_t v : landmarkVertices) {
        if (v >= n) {
            throw InvalidInput("nonrigid registration: landmark vertex " + std::to_string(v) + " out of range");
        }
    }
    for (const Triangle& t : templateTriangles) {
        if (t[0] >= n || t[1] >= n || t[2] >= n) {
            throw InvalidInput("nonrigid registration: a template triangle index is out of range");
        }
    }
    if (options.stiffness.empty()) {
        throw InvalidInput("nonrigid registration: empty stiffness schedule");
    }

    NonrigidResult result;
    result.solver = SpdSolver::name();

    // Normalised frame: centred on the template, unit RMS radius, so alpha/gamma/distances are unit-free.
    const Eigen::RowVector3d centre = templatePositions.colwise().mean();
    const double scale = std::sqrt((templatePositions.rowwise() - centre).rowwise().squaredNorm().mean());
    if (!(scale > 0.0)) {
        throw InvalidInput("nonrigid registration: the template is a single point");
    }
    const Positions v = (templatePositions.rowwise() - centre) / scale;
    Positions landmarkGoal = (landmarkTargets.rowwise() - centre) / scale;

    const auto edges = edgesOf(templateTriangles);
    const std::vector<bool> boundary = boundaryVerticesOf(templateTriangles, n);
    const std::vector<bool> nearHole = withinRings(boundary, edges, options.holeRings);
    std::vector<bool> inTriangle(n, false);
    for (const Triangle& t : templateTriangles) {
        for (std::uint32_t i : t) {
            inTriangle[i] = true;
        }
    }

    // Sparsity pattern: a dense 4x4 block per vertex (data and landmarks: w^2 v v^T), and per edge the diagonal
    // of the off-diagonal blocks (stiffness: G^2 is diagonal). Stiffness values are stored once and scaled.
    // Vertex i owns rows 4 * order[i] .. + 3: the blocks are laid out in fill-reducing order (blockOrder).
    const auto t0 = Clock::now();
    const std::vector<int> order = blockOrder(edges, n);
    const auto rowOf = [&](std::size_t i) { return static_cast<Eigen::Index>(4 * order[i]); };
    const Eigen::Array4d g2(1.0, 1.0, 1.0, options.gamma * options.gamma);
    // Per-edge stiffness multiplier (squared weight). Stiffer around openings: their rims have few data pairs
    // and fold first (eyelids, lips); around folds after the last stage (fold repair).
    std::vector<double> edgeFactor(edges.size(), 1.0);
    for (std::size_t k = 0; k < edges.size(); ++k) {
        const auto [i, j] = edges[k];
        if (nearHole[i] || nearHole[j]) {
            edgeFactor[k] = options.holeStiffness;
        }
    }
    // The pattern with the stiffness term alone (alpha = 1) as values. The 4x4 diagonal blocks are explicit
    // zeros, so every call gives the same pattern and value layout whatever the factors.
    auto stiffnessTerm = [&] {
        std::vector<Eigen::Triplet<double>> triplets;
        triplets.reserve(16 * n + 16 * edges.size());
        for (std::size_t i = 0; i < n; ++i) {
            for (int a = 0; a < 4; ++a) {
                for (int b = 0; b < 4; ++b) {
                    triplets.emplace_back(static_cast<int>(rowOf(i)) + a, static_cast<int>(rowOf(i)) + b, 0.0);
                }
            }
        }
        for (std::size_t k = 0; k < edges.size(); ++k) {
            const auto [i, j] = edges[k];
            const double e = edgeFactor[k];
            for (int a = 0; a < 4; ++a) {
                const int ri = static_cast<int>(rowOf(i)) + a;
                const int rj = static_cast<int>(rowOf(j)) + a;
                triplets.emplace_back(ri, ri, e * g2[a]);
                triplets.emplace_back(rj, rj, e * g2[a]);
                triplets.emplace_back(ri, rj, -e * g2[a]);
                triplets.emplace_back(rj, ri, -e * g2[a]);
            }
        }
        SparseMatrix m(static_cast<int>(4 * n), static_cast<int>(4 * n));
        m.setFromTriplets(triplets.begin(), triplets.end());
        m.makeCompressed();
        return m;
    };
    SparseMatrix stiffnessMatrix = stiffnessTerm(); // for the energy, and scaled into `matrix` at each factorisation
    SparseMatrix matrix = stiffnessMatrix;
    // Where each vertex's 4x4 diagonal block lives in the value array.
    std::vector<std::array<int, 16>> blockAt(n);
    for (std::size_t i = 0; i < n; ++i) {
        for (int a = 0; a < 4; ++a) {
            for (int b = 0; b < 4; ++b) {
                double* p = &matrix.coeffRef(static_cast<int>(rowOf(i)) + a, static_cast<int>(rowOf(i)) + b);
                blockAt[i][static_cast<std::size_t>(4 * a + b)] = static_cast<int>(p - matrix.valuePtr());
            }
        }
    }
    SpdSolver solver;
    solver.analyse(matrix);
    result.analyseSeconds = secondsSince(t0);

    Eigen::MatrixXd x(4 * n, 3); // stacked affines, identity to start
    for (std::size_t i = 0; i < n; ++i) {
        x.block<4, 3>(rowOf(i), 0) << 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0;
    }
    auto deformed = [&](const Eigen::MatrixXd& affines) {
        Positions p(static_cast<Eigen::Index>(n), 3);
        for (std::size_t i = 0; i < n; ++i) {
            const auto ii = static_cast<Eigen::Index>(i);
            p.row(ii) = v.row(ii) * affines.block<3, 3>(rowOf(i), 0) + affines.block<1, 3>(rowOf(i) + 3, 0);
        }
        return p;
    };
    Positions current = v;

    const double cosMax = std::cos(options.maxNormalAngleDegrees * std::numbers::pi / 180.0);
    const double cosHole = std::cos(options.holeNormalAngleDegrees * std::numbers::pi / 180.0);
    constexpr double tikhonov = 1e-8; // keeps vertices with neither data nor neighbours well posed
    std::vector<double> weight(n, 0.0);
    std::vector<double> factoredWeight(n, 0.0);
    auto homogeneous = [&](std::size_t i) {
        const auto ii = static_cast<Eigen::Index>(i);
        return Eigen::Vector4d(v(ii, 0), v(ii, 1), v(ii, 2), 1.0);
    };
    Positions goal(static_cast<Eigen::Index>(n), 3);
    std::vector<double> distance(n, 0.0);
    std::vector<char> candidate(n, 0);
    // Each vertex's answering element of the last query: the template moves little per iteration, so it
    // bounds the next search at once (ICT skin queries: 20 instead of 33 ms a pass, one thread).
    std::vector<std::uint32_t> element(n, std::numeric_limits<std::uint32_t>::max());

    // Closest points of `current`, the pairs accepted among them, and the energy E of x for those pairs
    // (normalised units). Fills weight, goal and the iteration's pair figures.
    // `only` (when given) limits the queries to its vertices; the others keep their last pairs.
    auto correspond = [&](double alpha, double beta, NonrigidIteration& log, const std::vector<bool>* only = nullptr) {
        const auto tq = Clock::now();
        const Positions normals = vertexNormals(current, templateTriangles);
        detail::parallelFor(
            n,
            [&](std::size_t begin, std::size_t end) {
                for (std::size_t i = begin; i < end; ++i) {
                    const auto ii = static_cast<Eigen::Index>(i);
                    if (only != nullptr && !(*only)[i]) {
                        continue;
                    }
                    candidate[i] = 0;
                    if (boundary[i] || !inTriangle[i]) {
                        continue;
                    }
                    const Eigen::Vector3d world = current.row(ii).transpose() * scale + centre.transpose();
                    const SurfaceSample s = target.closest(world, element[i]);
                    element[i] = s.element;
                    goal.row(ii) = (s.point.transpose() - centre) / scale;
                    distance[i] = s.sampleDistance / scale;
                    const double cosine = normals.row(ii).dot(s.normal.transpose());
                    const double agreement = options.unsignedTargetNormals ? std::abs(cosine) : cosine;
                    candidate[i] = (!s.onBoundary && agreement >= (nearHole[i] ? cosHole : cosMax)) ? 1 : 0;
                }
            },
            2048, options.threads);
        std::vector<double> accepted;
        accepted.reserve(n);
        for (std::size_t i = 0; i < n; ++i) {
            if (candidate[i] != 0 && distance[i] <= options.maxDistance) {
                accepted.push_back(distance[i]);
            }
        }
        double limit = options.maxDistance;
        if (!accepted.empty()) {
            std::nth_element(accepted.begin(), accepted.begin() + static_cast<std::ptrdiff_t>(accepted.size() / 2),
                             accepted.end());
            limit = std::min(limit,
                             std::max(options.minRejectDistance, options.rejectFactor * accepted[accepted.size() / 2]));
        }
        double sum2 = 0.0;
        log.acceptedPairs = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const bool ok = candidate[i] != 0 && distance[i] <= limit;
            weight[i] = ok ? 1.0 : 0.0;
            if (ok) {
                ++log.acceptedPairs;
                const auto ii = static_cast<Eigen::Index>(i);
                sum2 += (current.row(ii) - goal.row(ii)).squaredNorm();
            }
        }
        if (log.acceptedPairs == 0 && landmarkVertices.size() < 4) {
            throw InvalidInput("nonrigid registration: no template vertex found a compatible point on the face "
                               "(is the face near the landmarks?)");
        }
        log.rmsDistance =
            log.acceptedPairs > 0 ? std::sqrt(sum2 / static_cast<double>(log.acceptedPairs)) * scale : 0.0;
        double landmarks2 = 0.0;
        for (std::size_t l = 0; l < landmarkVertices.size(); ++l) {
            const auto ll = static_cast<Eigen::Index>(l);
            landmarks2 += (current.row(landmarkVertices[l]) - landmarkGoal.row(ll)).squaredNorm();
        }
        const double stiff2 = (x.transpose() * (stiffnessMatrix * x)).trace();
        log.querySeconds += secondsSince(tq);
        return sum2 + beta * beta * landmarks2 + alpha * alpha * stiff2;
    };

    // Normal matrix values for alpha, beta and the pairs of factoredWeight (the pattern is fixed).
    auto assemble = [&](double alpha, double beta) {
        double* values = matrix.valuePtr();
        const double a2 = alpha * alpha;
        const double* stiffnessValues = stiffnessMatrix.valuePtr();
        for (Eigen::Index k = 0; k < stiffnessMatrix.nonZeros(); ++k) {
            values[k] = a2 * stiffnessValues[k];
        }
        auto addBlock = [&](std::size_t i, double w2) {
            const Eigen::Vector4d vh = homogeneous(i);
            const Eigen::Matrix4d outer = w2 * vh * vh.transpose();
            for (int ra = 0; ra < 4; ++ra) {
                for (int cb = 0; cb < 4; ++cb) {
                    values[blockAt[i][static_cast<std::size_t>(4 * ra + cb)]] += outer(ra, cb);
                }
            }
        };
        for (std::size_t i = 0; i < n; ++i) {
            for (int ra = 0; ra < 4; ++ra) {
                values[blockAt[i][static_cast<std::size_t>(5 * ra)]] += tikhonov;
            }
            if (factoredWeight[i] > 0.0) {
                addBlock(i, factoredWeight[i] * factoredWeight[i]);
            }
        }
        for (std::size_t l = 0; l < landmarkVertices.size(); ++l) {
            addBlock(landmarkVertices[l], beta * beta);
        }
    };
    // Right-hand side for the pairs of factoredWeight: a pair dropped since pulls towards its current position.
    auto rightHandSide = [&](double beta) {
        Eigen::MatrixXd rhs = tikhonov * x;
        auto addRhs = [&](std::size_t i, double w2, const Eigen::RowVector3d& u) {
            rhs.block<4, 3>(rowOf(i), 0) += w2 * homogeneous(i) * u;
        };
        for (std::size_t i = 0; i < n; ++i) {
            if (factoredWeight[i] > 0.0) {
                const auto ii = static_cast<Eigen::Index>(i);
                addRhs(i, factoredWeight[i] * factoredWeight[i], weight[i] > 0.0 ? goal.row(ii) : current.row(ii));
            }
        }
        for (std::size_t l = 0; l < landmarkVertices.size(); ++l) {
            addRhs(landmarkVertices[l], beta * beta, landmarkGoal.row(static_cast<Eigen::Index>(l)));
        }
        return rhs;
    };
    // Shared by the stages and the fold repair: an iteration's log and progress; true once the stage converged.
    auto recordIteration = [&](NonrigidStage& stage, const NonrigidIteration& log, int it, double move) {
        stage.iterations.push_back(log);
        std::ostringstream detail;
        detail << "iteration " << it + 1 << ", pairs " << log.acceptedPairs << ", rms " << log.rmsDistance;
        reportUpdate(progress, static_cast<double>(it + 1) / options.maxInnerIterations, detail.str());
        stage.converged = move < options.convergence;
        return stage.converged;
    };
    auto closeStage = [&](NonrigidStage&& stage, Clock::time_point start) {
        stage.seconds = secondsSince(start);
        result.stages.push_back(std::move(stage));
        reportDone(progress);
    };
    // Fold repair solves for the affines of a patch around the folds only, the others held where they are:
    // a few hundred unknowns and a small factorisation per iteration instead of refactoring the whole system.
    auto repairPatch = [&](double alpha, double beta, const std::vector<bool>& patch) {
        NonrigidStage stage;
        stage.alpha = alpha;
        stage.beta = beta;
        stage.foldRepair = true;
        reportStage(progress, "nonrigid fold repair");
        const auto stageStart = Clock::now();
        std::vector<Eigen::Index> rows; // the patch's rows of the full system, in local order
        std::vector<Eigen::Index> localRow(4 * n, -1);
        std::size_t patchVertices = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (patch[i]) {
                ++patchVertices;
                for (int a = 0; a < 4; ++a) {
                    localRow[static_cast<std::size_t>(rowOf(i) + a)] = static_cast<Eigen::Index>(rows.size());
                    rows.push_back(rowOf(i) + a);
                }
            }
        }
        const auto m = static_cast<Eigen::Index>(rows.size());
        bool failed = false;
        for (int it = 0; it < options.maxInnerIterations; ++it) {
            NonrigidIteration log;
            log.energy = correspond(alpha, beta, log, &patch);
            const auto tf = Clock::now();
            factoredWeight = weight;
            assemble(alpha, beta);
            std::vector<Eigen::Triplet<double>> entries;
            for (Eigen::Index c = 0; c < matrix.outerSize(); ++c) {
                const Eigen::Index lc = localRow[static_cast<std::size_t>(c)];
                if (lc < 0) {
                    continue;
                }
                for (SparseMatrix::InnerIterator e(matrix, c); e; ++e) {
                    const Eigen::Index lr = localRow[static_cast<std::size_t>(e.row())];
                    if (lr >= 0) {
                        entries.emplace_back(static_cast<int>(lr), static_cast<int>(lc), e.value());
                    }
                }
            }
            SparseMatrix local(static_cast<int>(m), static_cast<int>(m));
            local.setFromTriplets(entries.begin(), entries.end());
            const Eigen::SimplicialLDLT<SparseMatrix> ldlt(local);
            if (ldlt.info() != Eigen::Success) {
                failed = true; // the repair is an improvement, not a requirement: keep the fit as it is
                break;
            }
            log.factorSeconds = secondsSince(tf);
            const auto ts = Clock::now();
            // The patch's equations with the held affines moved to the right: (b - A x)_p + A_pp x_p.
            const Eigen::MatrixXd residual = rightHandSide(beta) - matrix * x;
            Eigen::MatrixXd b(m, 3);
            Eigen::MatrixXd xp(m, 3);
            for (Eigen::Index k = 0; k < m; ++k) {
                b.row(k) = residual.row(rows[static_cast<std::size_t>(k)]);
                xp.row(k) = x.row(rows[static_cast<std::size_t>(k)]);
            }
            b += local * xp;
            const Eigen::MatrixXd solved = ldlt.solve(b);
            if (!solved.allFinite()) {
                failed = true;
                break;
            }
            for (Eigen::Index k = 0; k < m; ++k) {
                x.row(rows[static_cast<std::size_t>(k)]) = solved.row(k);
            }
            const Positions next = deformed(x);
            double move = 0.0;
            for (std::size_t i = 0; i < n; ++i) {
                if (patch[i]) {
                    move += (next.row(static_cast<Eigen::Index>(i)) - current.row(static_cast<Eigen::Index>(i))).norm();
                }
            }
            move /= static_cast<double>(patchVertices);
            current = next;
            log.meanMove = move * scale;
            log.solveSeconds = secondsSince(ts);
            if (recordIteration(stage, log, it, move)) {
                break;
            }
        }
        closeStage(std::move(stage), stageStart);
        return !failed;
    };
    auto runStage = [&](double alpha, double beta) {
        NonrigidStage stage;
        stage.alpha = alpha;
        stage.beta = beta;
        {
            std::ostringstream name;
            name << "nonrigid alpha=" << alpha;
            reportStage(progress, name.str());
        }
        const auto stageStart = Clock::now();
        AndersonAcceleration anderson(options.andersonDepth);
        Eigen::MatrixXd plain = x; // the last solve's own result, to fall back to
        double lastEnergy = std::numeric_limits<double>::infinity();
        bool extrapolated = false; // x is an Anderson extrapolation, not yet checked against the energy
        for (int it = 0; it < options.maxInnerIterations; ++it) {
            NonrigidIteration log;
            log.energy = correspond(alpha, beta, log);
            if (extrapolated && log.energy > lastEnergy) {
                // The extrapolation raised the energy (new pairs, a fold): take the plain step and start afresh.
                x = plain;
                current = deformed(x);
                anderson.reset();
                log.extrapolationRejected = true;
                log.energy = correspond(alpha, beta, log);
            }

            // The matrix depends on alpha, beta and which pairs are accepted, not on where they point: refactor
            // only at a stage's start or when enough pairs changed status. In between, a pair dropped since the
            // factorisation pulls towards its own current position (no force) and a new pair waits.
            std::size_t changed = 0;
            for (std::size_t i = 0; i < n; ++i) {
                changed += (weight[i] > 0.0) != (factoredWeight[i] > 0.0) ? 1 : 0;
            }
            const bool refactor =
                it == 0 || static_cast<double>(changed) > options.refactorShare * static_cast<double>(n);
            const auto tf = Clock::now();
            if (refactor) {
                factoredWeight = weight;
                anderson.reset(); // the fixed-point map changes with the matrix
                assemble(alpha, beta);
                solver.factorise(matrix);
                ++stage.factorisations;
                if (result.factorNonzeros == 0.0) {
                    std::tie(result.factorNonzeros, result.factorFlops) = solver.statistics();
                }
            }
            log.factorSeconds = secondsSince(tf);
            const auto ts = Clock::now();
            const Eigen::MatrixXd rhs = rightHandSide(beta);
            plain = solver.solve(rhs);
            const Positions next = deformed(plain);
            const double move = (next - current).rowwise().norm().mean();
            log.meanMove = move * scale;
            lastEnergy = log.energy;
            const bool done = move < options.convergence || it + 1 == options.maxInnerIterations;
            if (done) {
                x = plain;
                current = next;
                extrapolated = false;
            } else {
                extrapolated = anderson.step(x, plain);
                current = extrapolated ? deformed(x) : next;
            }
            log.solveSeconds = secondsSince(ts);
            if (recordIteration(stage, log, it, move)) {
                break;
            }
        }
        closeStage(std::move(stage), stageStart);
    };
    const double alpha0 = options.stiffness.front();
    for (const double alpha : options.stiffness) {
        runStage(alpha, std::max(options.landmarkFloor, options.landmarkWeight * alpha / alpha0));
    }
    // Fold repair (NonrigidOptions::foldRepairRounds): stiffer edges make the patch around a fold move as one
    // affine, which keeps its triangles oriented; only that patch is solved again. A round can also fold the
    // patch's free rim, so the fit with the fewest folds is kept.
    // Triangles turned over or collapsed (triangleShape, as the report counts them), and their vertices.
    auto foldsOf = [&](std::vector<bool>& folded) {
        std::fill(folded.begin(), folded.end(), false);
        std::size_t count = 0;
        for (const Triangle& t : templateTriangles) {
            if (triangleShape(v, current, t) != TriangleShape::Kept) {
                folded[t[0]] = folded[t[1]] = folded[t[2]] = true;
                ++count;
            }
        }
        return count;
    };
    std::vector<bool> folded(n, false);
    std::size_t folds = foldsOf(folded);
    Eigen::MatrixXd bestX = x;
    std::size_t bestFolds = folds;
    for (int round = 0; round < options.foldRepairRounds && folds > 0; ++round) {
        const std::vector<bool> around = withinRings(folded, edges, options.foldRings);
        for (std::size_t k = 0; k < edges.size(); ++k) {
            if (around[edges[k].first] && around[edges[k].second]) {
                edgeFactor[k] *= options.foldStiffness;
            }
        }
        stiffnessMatrix = stiffnessTerm();
        const double alpha = options.stiffness.back();
        if (!repairPatch(alpha, std::max(options.landmarkFloor, options.landmarkWeight * alpha / alpha0),
                         withinRings(folded, edges, options.foldRings + 2))) {
            current = deformed(x);
            folds = foldsOf(folded);
            break;
        }
        folds = foldsOf(folded);
        if (folds < bestFolds) {
            bestFolds = folds;
            bestX = x;
        }
    }
    if (folds > 0) { // the last round did not end the repair: go back to the round with the fewest folds
        x = bestX;
        current = deformed(x);
    }
    result.positions = (current * scale).rowwise() + centre;
    return result;
}

} // namespace facsmap
