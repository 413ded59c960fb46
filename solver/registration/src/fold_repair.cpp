#include "fold_repair.hpp"

#include "vertex_rings.hpp"

#include "facsmap/geometry/mesh_quality.hpp"

#include <Eigen/SparseCholesky>

#include <algorithm>
#include <utility>

namespace facsmap {

namespace {

using SparseMatrix = NicpSystem::SparseMatrix;

// The patch's rows of the full system in local order, and the local row of every row (-1: held).
struct PatchRows {
    std::vector<Eigen::Index> rows;
    std::vector<Eigen::Index> localRow;
    std::size_t vertices = 0;
};

PatchRows patchRows(const NicpSystem& system, const std::vector<bool>& patch) {
    const std::size_t n = system.vertexCount();
    PatchRows p;
    p.localRow.assign(4 * n, -1);
    for (std::size_t i = 0; i < n; ++i) {
        if (patch[i]) {
            ++p.vertices;
            for (int a = 0; a < 4; ++a) {
                p.localRow[static_cast<std::size_t>(system.rowOf(i) + a)] = static_cast<Eigen::Index>(p.rows.size());
                p.rows.push_back(system.rowOf(i) + a);
            }
        }
    }
    return p;
}

// The patch's block A_pp of `matrix`.
SparseMatrix patchMatrix(const SparseMatrix& matrix, const PatchRows& p) {
    std::vector<Eigen::Triplet<double>> entries;
    for (Eigen::Index c = 0; c < matrix.outerSize(); ++c) {
        const Eigen::Index lc = p.localRow[static_cast<std::size_t>(c)];
        if (lc < 0) {
            continue;
        }
        for (SparseMatrix::InnerIterator e(matrix, c); e; ++e) {
            const Eigen::Index lr = p.localRow[static_cast<std::size_t>(e.row())];
            if (lr >= 0) {
                entries.emplace_back(static_cast<int>(lr), static_cast<int>(lc), e.value());
            }
        }
    }
    const auto m = static_cast<int>(p.rows.size());
    SparseMatrix local(m, m);
    local.setFromTriplets(entries.begin(), entries.end());
    return local;
}

} // namespace

std::size_t countFolds(const Positions& rest, const Positions& current, std::span<const Triangle> triangles,
                       std::vector<bool>& folded) {
    std::fill(folded.begin(), folded.end(), false);
    std::size_t count = 0;
    for (const Triangle& t : triangles) {
        if (triangleShape(rest, current, t) != TriangleShape::Kept) {
            folded[t[0]] = folded[t[1]] = folded[t[2]] = true;
            ++count;
        }
    }
    return count;
}

bool repairPatch(NicpFit& fit, double alpha, double beta, const std::vector<bool>& patch) {
    NonrigidStage stage;
    stage.alpha = alpha;
    stage.beta = beta;
    stage.foldRepair = true;
    reportStage(fit.progress, "nonrigid fold repair");
    const Stopwatch stageWatch;
    NicpSystem& system = fit.system;
    const PatchRows p = patchRows(system, patch);
    const auto m = static_cast<Eigen::Index>(p.rows.size());
    bool failed = false;
    for (int it = 0; it < fit.maxInnerIterations; ++it) {
        NonrigidIteration log;
        log.energy = fit.correspond(alpha, beta, log, &patch);
        const Stopwatch factorWatch;
        fit.factoredWeight = fit.pairs.pairs().weight;
        system.assemble(alpha, beta, fit.factoredWeight);
        const SparseMatrix local = patchMatrix(system.matrix(), p);
        const Eigen::SimplicialLDLT<SparseMatrix> ldlt(local);
        if (ldlt.info() != Eigen::Success) {
            failed = true;
            break;
        }
        log.factorSeconds = factorWatch.seconds();
        const Stopwatch solveWatch;
        // The patch's equations with the held affines moved to the right: (b - A x)_p + A_pp x_p.
        const Eigen::MatrixXd residual =
            system.rightHandSide(beta, fit.x, fit.factoredWeight, fit.pairs.pairs(), fit.current) -
            system.matrix() * fit.x;
        Eigen::MatrixXd b(m, 3);
        Eigen::MatrixXd xp(m, 3);
        for (Eigen::Index k = 0; k < m; ++k) {
            b.row(k) = residual.row(p.rows[static_cast<std::size_t>(k)]);
            xp.row(k) = fit.x.row(p.rows[static_cast<std::size_t>(k)]);
        }
        b += local * xp;
        const Eigen::MatrixXd solved = ldlt.solve(b);
        if (!solved.allFinite()) {
            failed = true;
            break;
        }
        for (Eigen::Index k = 0; k < m; ++k) {
            fit.x.row(p.rows[static_cast<std::size_t>(k)]) = solved.row(k);
        }
        const Positions next = system.deformed(fit.x);
        double move = 0.0;
        for (std::size_t i = 0; i < system.vertexCount(); ++i) {
            if (patch[i]) {
                const auto ii = static_cast<Eigen::Index>(i);
                move += (next.row(ii) - fit.current.row(ii)).norm();
            }
        }
        move /= static_cast<double>(p.vertices);
        fit.current = next;
        log.meanMove = move * fit.scale;
        log.solveSeconds = solveWatch.seconds();
        if (fit.record(stage, log, it, move)) {
            break;
        }
    }
    fit.close(std::move(stage), stageWatch);
    return !failed;
}

void repairFolds(NicpFit& fit, std::span<const Triangle> triangles, const VertexAdjacency& adjacency,
                 const FoldRepairRules& rules, double alpha, double beta) {
    const Positions& rest = fit.system.rest();
    std::vector<bool> folded(fit.system.vertexCount(), false);
    std::size_t folds = countFolds(rest, fit.current, triangles, folded);
    Eigen::MatrixXd bestX = fit.x;
    std::size_t bestFolds = folds;
    for (int round = 0; round < rules.rounds && folds > 0; ++round) {
        fit.system.stiffen(withinRings(folded, adjacency, rules.rings), rules.stiffness);
        if (!repairPatch(fit, alpha, beta, withinRings(folded, adjacency, rules.rings + 2))) {
            fit.current = fit.system.deformed(fit.x);
            folds = countFolds(rest, fit.current, triangles, folded);
            break;
        }
        folds = countFolds(rest, fit.current, triangles, folded);
        if (folds < bestFolds) {
            bestFolds = folds;
            bestX = fit.x;
        }
    }
    if (folds > 0) { // the last round did not end the repair: go back to the round with the fewest folds
        fit.x = bestX;
        fit.current = fit.system.deformed(fit.x);
    }
}

} // namespace facsmap
