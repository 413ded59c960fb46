#pragma once
/// @file
/// The linear least-squares system of one NICP iteration (nonrigid_registration.hpp has the energy): for fixed pairs
///   E(X) = sum_i w_i^2 |v_i^T X_i - u_i|^2 + alpha^2 sum_(i,j) e_ij |G (X_i - X_j)|^2
///          + beta^2 sum_l |v_l^T X_l - t_l|^2,                         v_i = (x, y, z, 1), G = diag(1, 1, 1, gamma),
/// with e_ij the stiffness multiplier of edge (i, j). Its normal matrix A (plus a Tikhonov term, tikhonov * I, that
/// keeps vertices with neither data nor neighbours well posed) has one sparsity pattern for every alpha, beta and set
/// of pairs: a dense 4x4 block per vertex (data and landmarks: w^2 v v^T) and, per edge, the diagonal of the
/// off-diagonal blocks (G^2 is diagonal). Vertex i owns rows rowOf(i) .. + 3 of A and of X (4n x 3, the stacked
/// affines), the blocks laid out in a fill-reducing order of the vertex graph. Everything is in the normalised frame
/// (NormalisedFrame): unit-free.

#include "facsmap/core/mesh.hpp"
#include "facsmap/core/mesh_topology.hpp"

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace facsmap {

/// The frame the NICP works in: centred on the template, unit RMS radius, so its stiffness, weights and distances
/// mean the same in any unit.
struct NormalisedFrame {
    Eigen::RowVector3d centre;
    double scale = 1.0;

    /// The frame of `positions`. @throws InvalidInput when they are a single point.
    static NormalisedFrame of(const Positions& positions);
    Positions toFrame(const Positions& world) const;
    Positions toWorld(const Positions& normalised) const;
};

/// Closest-point pairs of an iteration: vertex i pulls towards goal.row(i) when weight[i] > 0 (weights are 0 or 1).
struct NicpPairs {
    Positions goal;
    std::vector<double> weight;
};

class NicpSystem {
  public:
    using SparseMatrix = Eigen::SparseMatrix<double>;
    static constexpr double tikhonov = 1e-8;

    /// `rest`: the template in the normalised frame; `edges`: its edges (a < b, no a == b); `edgeFactor`: the
    /// stiffness multiplier of each edge; landmark l pulls vertex landmarkVertices[l] towards landmarkGoal.row(l).
    /// Orders the blocks (the fill-reducing order) and lays out the pattern. @throws SolverError when ordering fails.
    NicpSystem(Positions rest, std::vector<Edge> edges, std::vector<double> edgeFactor, double gamma,
               std::span<const std::uint32_t> landmarkVertices, Positions landmarkGoal);

    std::size_t vertexCount() const noexcept { return static_cast<std::size_t>(rest_.rows()); }
    const Positions& rest() const noexcept { return rest_; }
    const std::vector<Edge>& edges() const noexcept { return edges_; }
    /// First row of vertex i's block.
    Eigen::Index rowOf(std::size_t i) const { return static_cast<Eigen::Index>(4 * order_[i]); }

    /// X with every affine the identity.
    Eigen::MatrixXd identityAffines() const;
    /// v_i^T X_i of every vertex.
    Positions deformed(const Eigen::MatrixXd& affines) const;

    /// Multiplies the stiffness multiplier of every edge with both ends in `region` by `factor`.
    void stiffen(const std::vector<bool>& region, double factor);

    /// The normal matrix for alpha, beta and the pairs with factoredWeight > 0 (the pattern never changes).
    void assemble(double alpha, double beta, const std::vector<double>& factoredWeight);
    /// The last assemble()'s matrix (before the first: the pattern, with the stiffness term for alpha = 1 as values).
    const SparseMatrix& matrix() const noexcept { return matrix_; }
    /// The right-hand side of the matrix assembled for `factoredWeight`: a pair factored then but not accepted in
    /// `pairs` now pulls towards its `current` position (no force); tikhonov * X keeps X where it is otherwise.
    Eigen::MatrixXd rightHandSide(double beta, const Eigen::MatrixXd& x, const std::vector<double>& factoredWeight,
                                  const NicpPairs& pairs, const Positions& current) const;
    /// E(X) for `pairs` (data term), alpha and beta; `current` is deformed(x).
    double energy(double alpha, double beta, const Eigen::MatrixXd& x, const Positions& current,
                  const NicpPairs& pairs) const;

  private:
    Eigen::Vector4d homogeneous(std::size_t i) const;
    SparseMatrix stiffnessTerm() const;

    Positions rest_;
    std::vector<Edge> edges_;
    std::vector<double> edgeFactor_;
    Eigen::Array4d g2_;
    std::vector<std::uint32_t> landmarkVertices_;
    Positions landmarkGoal_;
    std::vector<int> order_;                         // position of each vertex's block
    SparseMatrix stiffness_;                         // the stiffness term for alpha = 1, in the pattern of matrix_
    SparseMatrix matrix_;                            // the normal matrix
    std::vector<std::array<int, 16>> diagonalBlock_; // where each vertex's 4x4 diagonal block is in matrix_'s values
};

} // namespace facsmap
