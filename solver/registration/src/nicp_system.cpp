#include "nicp_system.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/numerics/detail/fixed_pattern_solver.hpp"

#include <cmath>
#include <utility>

namespace facsmap {

NormalisedFrame NormalisedFrame::of(const Positions& positions) {
    NormalisedFrame frame;
    frame.centre = positions.colwise().mean();
    frame.scale = std::sqrt((positions.rowwise() - frame.centre).rowwise().squaredNorm().mean());
    if (!(frame.scale > 0.0)) {
        throw InvalidInput("nonrigid registration: the template is a single point");
    }
    return frame;
}

Positions NormalisedFrame::toFrame(const Positions& world) const { return (world.rowwise() - centre) / scale; }

Positions NormalisedFrame::toWorld(const Positions& normalised) const {
    return (normalised * scale).rowwise() + centre;
}

namespace {

// Fill-reducing order of the template's vertices, from the vertex graph (n nodes) rather than the 4n x 4n
// matrix: every vertex is a dense 4x4 block, so ordering the blocks is as good as ordering the scalars and 16x
// cheaper. Measured on the ICT skin (11,248 vertices): CHOLMOD's default (AMD on the scalars) gave
// lnz 6.3e6 and 2.55e9 flops per factorisation; nested dissection of the vertex graph gives lnz 4.85e6 and
// 1.25e9 flops (factorisation 1.5-2x faster) in 0.08 s, where METIS on the scalar matrix takes 0.5 s.
// Returns the position of each vertex in the new order.
std::vector<int> blockOrder(const std::vector<Edge>& edges, std::size_t n) {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(n + edges.size());
    for (std::size_t i = 0; i < n; ++i) {
        triplets.emplace_back(static_cast<int>(i), static_cast<int>(i), 1.0);
    }
    for (const Edge& edge : edges) {
        triplets.emplace_back(static_cast<int>(edge.b), static_cast<int>(edge.a), 1.0); // lower triangle: b > a
    }
    Eigen::SparseMatrix<double> graph(static_cast<int>(n), static_cast<int>(n));
    graph.setFromTriplets(triplets.begin(), triplets.end());
    graph.makeCompressed();
    return detail::fillReducingOrder(graph);
}

} // namespace

NicpSystem::NicpSystem(Positions rest, std::vector<Edge> edges, std::vector<double> edgeFactor, double gamma,
                       std::span<const std::uint32_t> landmarkVertices, Positions landmarkGoal)
    : rest_(std::move(rest)), edges_(std::move(edges)), edgeFactor_(std::move(edgeFactor)),
      g2_(1.0, 1.0, 1.0, gamma * gamma), landmarkVertices_(landmarkVertices.begin(), landmarkVertices.end()),
      landmarkGoal_(std::move(landmarkGoal)) {
    const std::size_t n = vertexCount();
    order_ = blockOrder(edges_, n);
    stiffness_ = stiffnessTerm();
    matrix_ = stiffness_;
    diagonalBlock_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        for (int a = 0; a < 4; ++a) {
            for (int b = 0; b < 4; ++b) {
                double* p = &matrix_.coeffRef(static_cast<int>(rowOf(i)) + a, static_cast<int>(rowOf(i)) + b);
                diagonalBlock_[i][static_cast<std::size_t>(4 * a + b)] = static_cast<int>(p - matrix_.valuePtr());
            }
        }
    }
}

// The pattern with the stiffness term alone (alpha = 1) as values. The 4x4 diagonal blocks are explicit zeros, so
// every call gives the same pattern and value layout whatever the multipliers.
NicpSystem::SparseMatrix NicpSystem::stiffnessTerm() const {
    const std::size_t n = vertexCount();
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(16 * n + 16 * edges_.size());
    for (std::size_t i = 0; i < n; ++i) {
        for (int a = 0; a < 4; ++a) {
            for (int b = 0; b < 4; ++b) {
                triplets.emplace_back(static_cast<int>(rowOf(i)) + a, static_cast<int>(rowOf(i)) + b, 0.0);
            }
        }
    }
    for (std::size_t k = 0; k < edges_.size(); ++k) {
        const std::size_t i = edges_[k].a;
        const std::size_t j = edges_[k].b;
        const double e = edgeFactor_[k];
        for (int a = 0; a < 4; ++a) {
            const int ri = static_cast<int>(rowOf(i)) + a;
            const int rj = static_cast<int>(rowOf(j)) + a;
            triplets.emplace_back(ri, ri, e * g2_[a]);
            triplets.emplace_back(rj, rj, e * g2_[a]);
            triplets.emplace_back(ri, rj, -e * g2_[a]);
            triplets.emplace_back(rj, ri, -e * g2_[a]);
        }
    }
    SparseMatrix m(static_cast<int>(4 * n), static_cast<int>(4 * n));
    m.setFromTriplets(triplets.begin(), triplets.end());
    m.makeCompressed();
    return m;
}

void NicpSystem::stiffen(const std::vector<bool>& region, double factor) {
    for (std::size_t k = 0; k < edges_.size(); ++k) {
        if (region[edges_[k].a] && region[edges_[k].b]) {
            edgeFactor_[k] *= factor;
        }
    }
    stiffness_ = stiffnessTerm();
}

Eigen::Vector4d NicpSystem::homogeneous(std::size_t i) const {
    const auto ii = static_cast<Eigen::Index>(i);
    return Eigen::Vector4d(rest_(ii, 0), rest_(ii, 1), rest_(ii, 2), 1.0);
}

Eigen::MatrixXd NicpSystem::identityAffines() const {
    const std::size_t n = vertexCount();
    Eigen::MatrixXd x(4 * n, 3);
    for (std::size_t i = 0; i < n; ++i) {
        x.block<4, 3>(rowOf(i), 0) << 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0;
    }
    return x;
}

Positions NicpSystem::deformed(const Eigen::MatrixXd& affines) const {
    const std::size_t n = vertexCount();
    Positions p(static_cast<Eigen::Index>(n), 3);
    for (std::size_t i = 0; i < n; ++i) {
        const auto ii = static_cast<Eigen::Index>(i);
        p.row(ii) = rest_.row(ii) * affines.block<3, 3>(rowOf(i), 0) + affines.block<1, 3>(rowOf(i) + 3, 0);
    }
    return p;
}

void NicpSystem::assemble(double alpha, double beta, const std::vector<double>& factoredWeight) {
    double* values = matrix_.valuePtr();
    const double a2 = alpha * alpha;
    const double* stiffnessValues = stiffness_.valuePtr();
    for (Eigen::Index k = 0; k < stiffness_.nonZeros(); ++k) {
        values[k] = a2 * stiffnessValues[k];
    }
    auto addBlock = [&](std::size_t i, double w2) {
        const Eigen::Vector4d vh = homogeneous(i);
        const Eigen::Matrix4d outer = w2 * vh * vh.transpose();
        for (int ra = 0; ra < 4; ++ra) {
            for (int cb = 0; cb < 4; ++cb) {
                values[diagonalBlock_[i][static_cast<std::size_t>(4 * ra + cb)]] += outer(ra, cb);
            }
        }
    };
    for (std::size_t i = 0; i < vertexCount(); ++i) {
        for (int ra = 0; ra < 4; ++ra) {
            values[diagonalBlock_[i][static_cast<std::size_t>(5 * ra)]] += tikhonov;
        }
        if (factoredWeight[i] > 0.0) {
            addBlock(i, factoredWeight[i] * factoredWeight[i]);
        }
    }
    for (const std::uint32_t l : landmarkVertices_) {
        addBlock(l, beta * beta);
    }
}

Eigen::MatrixXd NicpSystem::rightHandSide(double beta, const Eigen::MatrixXd& x,
                                          const std::vector<double>& factoredWeight, const NicpPairs& pairs,
                                          const Positions& current) const {
    Eigen::MatrixXd rhs = tikhonov * x;
    auto addRhs = [&](std::size_t i, double w2, const Eigen::RowVector3d& u) {
        rhs.block<4, 3>(rowOf(i), 0) += w2 * homogeneous(i) * u;
    };
    for (std::size_t i = 0; i < vertexCount(); ++i) {
        if (factoredWeight[i] > 0.0) {
            const auto ii = static_cast<Eigen::Index>(i);
            addRhs(i, factoredWeight[i] * factoredWeight[i],
                   pairs.weight[i] > 0.0 ? pairs.goal.row(ii) : current.row(ii));
        }
    }
    for (std::size_t l = 0; l < landmarkVertices_.size(); ++l) {
        addRhs(landmarkVertices_[l], beta * beta, landmarkGoal_.row(static_cast<Eigen::Index>(l)));
    }
    return rhs;
}

double NicpSystem::energy(double alpha, double beta, const Eigen::MatrixXd& x, const Positions& current,
                          const NicpPairs& pairs) const {
    double sum2 = 0.0;
    for (std::size_t i = 0; i < vertexCount(); ++i) {
        if (pairs.weight[i] > 0.0) {
            const auto ii = static_cast<Eigen::Index>(i);
            sum2 += (current.row(ii) - pairs.goal.row(ii)).squaredNorm();
        }
    }
    double landmarks2 = 0.0;
    for (std::size_t l = 0; l < landmarkVertices_.size(); ++l) {
        const auto ll = static_cast<Eigen::Index>(l);
        landmarks2 += (current.row(landmarkVertices_[l]) - landmarkGoal_.row(ll)).squaredNorm();
    }
    const double stiff2 = (x.transpose() * (stiffness_ * x)).trace();
    return sum2 + beta * beta * landmarks2 + alpha * alpha * stiff2;
}

} // namespace facsmap
