#include "facsmap/registration/nonrigid_registration.hpp"

#include "anderson_acceleration.hpp"
#include "fold_repair.hpp"
#include "nicp_correspondence.hpp"
#include "nicp_fit.hpp"
#include "nicp_system.hpp"
#include "vertex_rings.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/mesh_topology.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/numerics/detail/fixed_pattern_solver.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <tuple>

namespace facsmap {

namespace {

void checkInputs(const Positions& templatePositions, std::span<const Triangle> templateTriangles,
                 std::span<const std::uint32_t> landmarkVertices, const Positions& landmarkTargets,
                 const NonrigidOptions& options) {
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
}

Faces facesOf(std::span<const Triangle> triangles) {
    Faces faces;
    faces.reserve(triangles.size(), 3 * triangles.size());
    for (const Triangle& t : triangles) {
        faces.add(t);
    }
    return faces;
}

// Per-edge stiffness multiplier (squared weight): stiffer around openings, whose rims have few data pairs and fold
// first (eyelids, lips).
std::vector<double> holeStiffness(const std::vector<Edge>& edges, const std::vector<bool>& nearHole,
                                  const NonrigidOptions& options) {
    std::vector<double> factor(edges.size(), 1.0);
    for (std::size_t k = 0; k < edges.size(); ++k) {
        if (nearHole[edges[k].a] || nearHole[edges[k].b]) {
            factor[k] = options.holeStiffness;
        }
    }
    return factor;
}

PairRules pairRules(const NonrigidOptions& options) {
    PairRules rules;
    rules.cosMaxNormalAngle = std::cos(options.maxNormalAngleDegrees * std::numbers::pi / 180.0);
    rules.cosHoleNormalAngle = std::cos(options.holeNormalAngleDegrees * std::numbers::pi / 180.0);
    rules.unsignedTargetNormals = options.unsignedTargetNormals;
    rules.maxDistance = options.maxDistance;
    rules.rejectFactor = options.rejectFactor;
    rules.minRejectDistance = options.minRejectDistance;
    rules.threads = options.threads;
    return rules;
}

// beta of the stage with stiffness alpha: landmarkWeight scaled down with alpha, never below landmarkFloor.
double landmarkWeightAt(const NonrigidOptions& options, double alpha) {
    const double alpha0 = options.stiffness.front();
    return std::max(options.landmarkFloor, options.landmarkWeight * alpha / alpha0);
}

// One stiffness stage: inner iterations of pairing and solving, Anderson-accelerated, until the fit stops moving.
void runStage(NicpFit& fit, detail::FixedPatternSolver& solver, const NonrigidOptions& options, double alpha,
              double beta) {
    NicpSystem& system = fit.system;
    const std::size_t n = system.vertexCount();
    NonrigidStage stage;
    stage.alpha = alpha;
    stage.beta = beta;
    {
        std::ostringstream name;
        name << "nonrigid alpha=" << alpha;
        reportStage(fit.progress, name.str());
    }
    const Stopwatch stageWatch;
    AndersonAcceleration anderson(options.andersonDepth);
    Eigen::MatrixXd plain = fit.x; // the last solve's own result, to fall back to
    double lastEnergy = std::numeric_limits<double>::infinity();
    bool extrapolated = false; // x is an Anderson extrapolation, not yet checked against the energy
    for (int it = 0; it < options.maxInnerIterations; ++it) {
        NonrigidIteration log;
        log.energy = fit.correspond(alpha, beta, log);
        if (extrapolated && log.energy > lastEnergy) {
            // The extrapolation raised the energy (new pairs, a fold): take the plain step and start afresh.
            fit.x = plain;
            fit.current = system.deformed(fit.x);
            anderson.reset();
            log.extrapolationRejected = true;
            log.energy = fit.correspond(alpha, beta, log);
        }

        // The matrix depends on alpha, beta and which pairs are accepted, not on where they point: refactor only at
        // a stage's start or when enough pairs changed status. In between, a pair dropped since the factorisation
        // pulls towards its own current position (no force) and a new pair waits.
        const std::vector<double>& weight = fit.pairs.pairs().weight;
        std::size_t changed = 0;
        for (std::size_t i = 0; i < n; ++i) {
            changed += (weight[i] > 0.0) != (fit.factoredWeight[i] > 0.0) ? 1 : 0;
        }
        const bool refactor = it == 0 || static_cast<double>(changed) > options.refactorShare * static_cast<double>(n);
        const Stopwatch factorWatch;
        if (refactor) {
            fit.factoredWeight = weight;
            anderson.reset(); // the fixed-point map changes with the matrix
            system.assemble(alpha, beta, fit.factoredWeight);
            solver.factorise(system.matrix());
            ++stage.factorisations;
            if (fit.result.factorNonzeros == 0.0) {
                std::tie(fit.result.factorNonzeros, fit.result.factorFlops) = solver.statistics();
            }
        }
        log.factorSeconds = factorWatch.seconds();
        const Stopwatch solveWatch;
        const Eigen::MatrixXd rhs =
            system.rightHandSide(beta, fit.x, fit.factoredWeight, fit.pairs.pairs(), fit.current);
        plain = solver.solve(rhs);
        const Positions next = system.deformed(plain);
        const double move = (next - fit.current).rowwise().norm().mean();
        log.meanMove = move * fit.scale;
        lastEnergy = log.energy;
        const bool done = move < options.convergence || it + 1 == options.maxInnerIterations;
        if (done) {
            fit.x = plain;
            fit.current = next;
            extrapolated = false;
        } else {
            extrapolated = anderson.step(fit.x, plain);
            fit.current = extrapolated ? system.deformed(fit.x) : next;
        }
        log.solveSeconds = solveWatch.seconds();
        if (fit.record(stage, log, it, move)) {
            break;
        }
    }
    fit.close(std::move(stage), stageWatch);
}

} // namespace

NonrigidResult nonrigidRegister(const Positions& templatePositions, std::span<const Triangle> templateTriangles,
                                const SurfaceQuery& target, std::span<const std::uint32_t> landmarkVertices,
                                const Positions& landmarkTargets, const NonrigidOptions& options, Progress* progress) {
    checkInputs(templatePositions, templateTriangles, landmarkVertices, landmarkTargets, options);
    const auto n = static_cast<std::size_t>(templatePositions.rows());
    NonrigidResult result;
    result.solver = detail::FixedPatternSolver::name();
    const NormalisedFrame frame = NormalisedFrame::of(templatePositions);

    const Faces faces = facesOf(templateTriangles);
    std::vector<Edge> edges = edgesOf(faces);
    std::erase_if(edges, [](const Edge& e) { return e.a == e.b; }); // a degenerate triangle's collapsed side
    const VertexAdjacency adjacency = vertexAdjacency(faces, n);
    const std::vector<bool> boundary = boundaryVertices(faces, n);
    std::vector<bool> nearHole = withinRings(boundary, adjacency, options.holeRings);

    const Stopwatch analyseWatch;
    std::vector<double> edgeFactor = holeStiffness(edges, nearHole, options);
    NicpSystem system(frame.toFrame(templatePositions), std::move(edges), std::move(edgeFactor), options.gamma,
                      landmarkVertices, frame.toFrame(landmarkTargets));
    detail::FixedPatternSolver solver;
    solver.analyse(system.matrix());
    result.analyseSeconds = analyseWatch.seconds();

    ClosestPointPairs pairs(target, templateTriangles, frame, boundary, std::move(nearHole), pairRules(options));
    NicpFit fit{.system = system,
                .pairs = pairs,
                .maxInnerIterations = options.maxInnerIterations,
                .convergence = options.convergence,
                .progress = progress,
                .result = result,
                .scale = frame.scale,
                .landmarkCount = landmarkVertices.size(),
                .x = system.identityAffines(),
                .current = system.rest(),
                .factoredWeight = std::vector<double>(n, 0.0)};
    for (const double alpha : options.stiffness) {
        runStage(fit, solver, options, alpha, landmarkWeightAt(options, alpha));
    }
    const double lastAlpha = options.stiffness.back();
    const FoldRepairRules foldRules{options.foldRepairRounds, options.foldRings, options.foldStiffness};
    repairFolds(fit, templateTriangles, adjacency, foldRules, lastAlpha, landmarkWeightAt(options, lastAlpha));
    result.positions = frame.toWorld(fit.current);
    return result;
}

} // namespace facsmap
