#include "facsmap/solver/nonrigid_registration.hpp"

#include "facsmap/solver/error.hpp"
#include "facsmap/solver/point_normals.hpp"
#include "parallel_for.hpp"

#include <Eigen/SparseCore>
#include <Eigen/SparseCholesky>
#ifdef FACSMAP_HAVE_CHOLMOD
#include <Eigen/CholmodSupport>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <queue>
#include <sstream>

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

// Symmetric positive definite solver whose symbolic analysis happens once; numeric factorisation per call.
class SpdSolver {
public:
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
    Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower> solver_;
#endif
};

// Vertices within `rings` edges of a template boundary vertex.
std::vector<bool> nearBoundary(const std::vector<bool>& boundary,
                               const std::vector<std::pair<std::uint32_t, std::uint32_t>>& edges, int rings) {
    const std::size_t n = boundary.size();
    std::vector<std::vector<std::uint32_t>> adjacency(n);
    for (const auto& [a, b] : edges) {
        adjacency[a].push_back(b);
        adjacency[b].push_back(a);
    }
    std::vector<int> depth(n, -1);
    std::queue<std::uint32_t> queue;
    for (std::size_t i = 0; i < n; ++i) {
        if (boundary[i]) {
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
                                const Positions& landmarkTargets, const NonrigidOptions& options,
                                Progress* progress) {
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
    const std::vector<bool> nearHole = nearBoundary(boundary, edges, options.holeRings);
    std::vector<bool> inTriangle(n, false);
    for (const Triangle& t : templateTriangles) {
        for (std::uint32_t i : t) {
            inTriangle[i] = true;
        }
    }

    // Sparsity pattern: a dense 4x4 block per vertex (data and landmarks: w^2 v v^T), and per edge the diagonal
    // of the off-diagonal blocks (stiffness: G^2 is diagonal). Stiffness values are stored once and scaled.
    const auto t0 = Clock::now();
    const Eigen::Array4d g2(1.0, 1.0, 1.0, options.gamma * options.gamma);
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(16 * n + 8 * edges.size());
    for (std::size_t i = 0; i < n; ++i) {
        for (int a = 0; a < 4; ++a) {
            for (int b = 0; b < 4; ++b) {
                triplets.emplace_back(static_cast<int>(4 * i) + a, static_cast<int>(4 * i) + b, 0.0);
            }
        }
    }
    for (const auto& [i, j] : edges) {
        // Stiffer around openings: their rims have few data pairs and fold first (eyelids, lips).
        const double e = (nearHole[i] || nearHole[j]) ? options.holeStiffness : 1.0;
        for (int a = 0; a < 4; ++a) {
            const int ri = static_cast<int>(4 * i) + a;
            const int rj = static_cast<int>(4 * j) + a;
            triplets.emplace_back(ri, ri, e * g2[a]);
            triplets.emplace_back(rj, rj, e * g2[a]);
            triplets.emplace_back(ri, rj, -e * g2[a]);
            triplets.emplace_back(rj, ri, -e * g2[a]);
        }
    }
    SparseMatrix matrix(static_cast<int>(4 * n), static_cast<int>(4 * n));
    matrix.setFromTriplets(triplets.begin(), triplets.end());
    matrix.makeCompressed();
    triplets = {};
    const Eigen::VectorXd stiffnessValues = Eigen::Map<const Eigen::VectorXd>(matrix.valuePtr(), matrix.nonZeros());
    // Where each vertex's 4x4 diagonal block lives in the value array.
    std::vector<std::array<int, 16>> blockAt(n);
    for (std::size_t i = 0; i < n; ++i) {
        for (int a = 0; a < 4; ++a) {
            for (int b = 0; b < 4; ++b) {
                double* p = &matrix.coeffRef(static_cast<int>(4 * i) + a, static_cast<int>(4 * i) + b);
                blockAt[i][static_cast<std::size_t>(4 * a + b)] = static_cast<int>(p - matrix.valuePtr());
            }
        }
    }
    SpdSolver solver;
    solver.analyse(matrix);
    result.analyseSeconds = secondsSince(t0);

    Eigen::MatrixXd x(4 * n, 3); // stacked affines, identity to start
    for (std::size_t i = 0; i < n; ++i) {
        x.block<4, 3>(static_cast<Eigen::Index>(4 * i), 0) << 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0;
    }
    auto deformed = [&](const Eigen::MatrixXd& affines) {
        Positions p(static_cast<Eigen::Index>(n), 3);
        for (std::size_t i = 0; i < n; ++i) {
            const auto ii = static_cast<Eigen::Index>(i);
            p.row(ii) = v.row(ii) * affines.block<3, 3>(4 * ii, 0) + affines.block<1, 3>(4 * ii + 3, 0);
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

    const double alpha0 = options.stiffness.front();
    for (std::size_t stageIndex = 0; stageIndex < options.stiffness.size(); ++stageIndex) {
        const double alpha = options.stiffness[stageIndex];
        const double beta = std::max(options.landmarkFloor, options.landmarkWeight * alpha / alpha0);
        NonrigidStage stage;
        stage.alpha = alpha;
        stage.beta = beta;
        {
            std::ostringstream name;
            name << "nonrigid alpha=" << alpha;
            reportStage(progress, name.str());
        }
        const auto stageStart = Clock::now();
        for (int it = 0; it < options.maxInnerIterations; ++it) {
            NonrigidIteration log;
            auto tq = Clock::now();
            const Positions normals = vertexNormals(current, templateTriangles);
            detail::parallelFor(n, [&](std::size_t begin, std::size_t end) {
                for (std::size_t i = begin; i < end; ++i) {
                    const auto ii = static_cast<Eigen::Index>(i);
                    candidate[i] = 0;
                    if (boundary[i] || !inTriangle[i]) {
                        continue;
                    }
                    const Eigen::Vector3d world = current.row(ii).transpose() * scale + centre.transpose();
                    const SurfaceSample s = target.closest(world);
                    goal.row(ii) = (s.point.transpose() - centre) / scale;
                    distance[i] = s.sampleDistance / scale;
                    const double agreement = normals.row(ii).dot(s.normal.transpose());
                    candidate[i] = (!s.onBoundary && agreement >= (nearHole[i] ? cosHole : cosMax)) ? 1 : 0;
                }
            });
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
                limit = std::min(limit, std::max(options.minRejectDistance,
                                                 options.rejectFactor * accepted[accepted.size() / 2]));
            }
            double sum2 = 0.0;
            for (std::size_t i = 0; i < n; ++i) {
                const bool ok = candidate[i] != 0 && distance[i] <= limit;
                weight[i] = ok ? 1.0 : 0.0;
                if (ok) {
                    ++log.acceptedPairs;
                    sum2 += (current.row(static_cast<Eigen::Index>(i)) - goal.row(static_cast<Eigen::Index>(i)))
                                .squaredNorm();
                }
            }
            if (log.acceptedPairs == 0 && landmarkVertices.size() < 4) {
                throw InvalidInput("nonrigid registration: no template vertex found a compatible point on the face "
                                   "(is the face near the landmarks?)");
            }
            log.rmsDistance = log.acceptedPairs > 0 ? std::sqrt(sum2 / static_cast<double>(log.acceptedPairs)) * scale : 0.0;
            log.querySeconds = secondsSince(tq);

            // The matrix depends on alpha, beta and which pairs are accepted, not on where they point: refactor
            // only at a stage's start or when enough pairs changed status. In between, a pair dropped since the
            // factorisation pulls towards its own current position (no force) and a new pair waits.
            std::size_t changed = 0;
            for (std::size_t i = 0; i < n; ++i) {
                changed += (weight[i] > 0.0) != (factoredWeight[i] > 0.0) ? 1 : 0;
            }
            const bool refactor = it == 0 || static_cast<double>(changed) > options.refactorShare * static_cast<double>(n);
            const auto tf = Clock::now();
            if (refactor) {
                factoredWeight = weight;
                double* values = matrix.valuePtr();
                const double a2 = alpha * alpha;
                for (Eigen::Index k = 0; k < stiffnessValues.size(); ++k) {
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
                solver.factorise(matrix);
                ++stage.factorisations;
            }
            log.factorSeconds = secondsSince(tf);
            const auto ts = Clock::now();
            Eigen::MatrixXd rhs = tikhonov * x;
            auto addRhs = [&](std::size_t i, double w2, const Eigen::RowVector3d& u) {
                rhs.block<4, 3>(static_cast<Eigen::Index>(4 * i), 0) += w2 * homogeneous(i) * u;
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
            x = solver.solve(rhs);
            const Positions next = deformed(x);
            log.solveSeconds = secondsSince(ts);
            const double move = (next - current).rowwise().norm().mean();
            log.meanMove = move * scale;
            current = next;
            stage.iterations.push_back(log);
            std::ostringstream detail;
            detail << "iteration " << it + 1 << ", pairs " << log.acceptedPairs << ", rms " << log.rmsDistance;
            reportUpdate(progress, static_cast<double>(it + 1) / options.maxInnerIterations, detail.str());
            if (move < options.convergence) {
                stage.converged = true;
                break;
            }
        }
        stage.seconds = secondsSince(stageStart);
        result.stages.push_back(std::move(stage));
        reportDone(progress);
    }
    result.positions = (current * scale).rowwise() + centre;
    return result;
}

} // namespace facsmap
