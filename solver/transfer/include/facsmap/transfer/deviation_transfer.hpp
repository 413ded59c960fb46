#pragma once
/// @file
/// Deviation transfer (docs/METHOD.md section 2): per-vertex 1-ring transforms of the source AU frames applied to a
/// conformed target, solved as one sparse least-squares system that is factored once per target.
///
/// Unknowns are the template-space displacements D = x - v^t (n x 3; x, y, z share one matrix). Energy:
///   sum_i sum_{j in ring(i)} w_ij ||(D_i - D_j) - r_ij||^2   edge term, w_ij uniform or the TARGET's cotangent weights
///   + lambda_n sum_i ||(L_t D)_i - c_i||^2                     curvature normals, L_t the target's cotangent Laplacian
///   + mu sum_{a in anchors} ||D_a||^2                          gauge: one anchor set per target, valid for every AU
/// With M the linear part of the source-to-target similarity (identity when both are in one frame) and
/// T' = M T M^-1, the targets are the transformed target 1-ring: r_ij = T'_i e^t_ij - e^t_ij (e^t = v^t_i - v^t_j) and
/// c_i = T'_i delta^t_i - delta^t_i, where delta^t = L_t v^t is the target's mean curvature normal in the units of L x
/// (2 A H n). That is the plain method ("Plain").
///
/// Our addition (documented choice, on by default): the part of the source 1-ring deformation that a 3x3 transform
/// cannot express, e~_ij - T_i e_ij (and delta~_i - T_i delta_i), is carried over as well ("Residual"):
///   r_ij = M (e~_ij - T_i e_ij) + T'_i e^t_ij - e^t_ij.
/// A 1-ring of 6 edges plus a normal has 21 numbers but T only 9, so the plain fit discards local detail (lid margins,
/// lip creases, the fold of a blink); carrying the residual keeps it, and a target identical to the source then
/// reproduces the source deformation exactly. The transform still adapts the motion to the target's own 1-ring
/// shapes: the difference between target and source 1-rings is what T acts on.
///
/// The normal equations' matrix depends on the target only; it is factored once in the constructor and every AU
/// (x, y and z) is one column of a single multi-column back-substitution.

#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/transfer/one_ring_transform.hpp"
#include "facsmap/numerics/factor_cache.hpp"
#include "facsmap/numerics/prefactored_solver.hpp"

#include <Eigen/Core>
#include <Eigen/Sparse>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace facsmap {

enum class EdgeWeighting { Cotangent, Uniform };
enum class TransferMode { Residual, Plain };

struct DeviationTransferOptions {
    TransferMode mode = TransferMode::Residual;
    /// Uniform by default: as accurate as the target's cotangent weights on ICT identity targets, and it never
    /// degenerates on slivers (docs/tuning.md).
    EdgeWeighting edgeWeighting = EdgeWeighting::Uniform;
    /// lambda_n. Off by default (documented choice): with the residual carried the curvature-normal term hardly
    /// changes the error, while its L^T L block triples the factor's fill and the solve time (docs/tuning.md).
    /// Set it > 0 for the full energy of docs/METHOD.md section 2.
    double normalWeight = 0.0;
    /// Passes of 1-ring averaging of the per-vertex transforms before they are applied (0 = raw 1-ring fits).
    /// A 3x3 fitted to 6-7 vectors is noisy, and that noise multiplies the target-vs-source shape difference;
    /// averaging measures the deformation gradient over a few rings instead (20 passes ~ a 4-5 ring radius).
    /// Detail is not lost: the residual of the smoothed transform is carried. Larger values tend towards copying
    /// the source displacement. The deviations T - I are smoothed and applied in single precision (a rounding of
    /// ~1e-7 of the deviation; it halves the bytes of the largest per-AU cost).
    int transformSmoothing = 20;
    double anchorWeight = 10.0; ///< mu
    /// Optional local/global refinement towards the paper's edge lengths |e^t| |e~| / |e| (0 = off). The global
    /// step reuses the factorisation.
    int edgeLengthIterations = 0;
    /// Linear part (s R) of the similarity taking the source frame to the target frame.
    Eigen::Matrix3d sourceToTarget = Eigen::Matrix3d::Identity();
    OneRingOptions oneRing;
    /// Eigen's SimplicialLDLT by default: with Debian's reference BLAS it factors and solves templates of this size
    /// faster than CHOLMOD does (docs/tuning.md).
    SolverBackend solverBackend = SolverBackend::EigenLdlt;
    /// Threads of a transfer: the per-AU transforms and right-hand sides, the solve and the residual (0: the cores,
    /// at most 16). Results do not depend on it (tested).
    unsigned threads = 0;
};

/// Vertices whose motion in every source shape stays within relativeTolerance times the largest motion of any
/// vertex in any shape: the anchor set that is valid for every AU. Append a template's known far-from-face region
/// (if it has one) before passing the set to DeviationTransfer; duplicates are harmless.
/// @throws InvalidInput when a shape's size differs from the neutral's or a coordinate is non-finite.
std::vector<std::uint32_t> stillVertices(const Positions& sourceNeutral, std::span<const Positions> sourceShapes,
                                         double relativeTolerance = 1.0e-3);

/// The source side of a transfer, prepared once per source neutral: its 1-rings, transform basis and Laplacian.
class TransferSource {
  public:
    /// @throws InvalidInput when positions are non-finite or triangles are out of range.
    TransferSource(const Positions& sourceNeutral, std::span<const Triangle> triangles,
                   const OneRingOptions& options = {});
    const Positions& neutral() const noexcept { return neutral_; }
    const OneRings& rings() const noexcept { return rings_; }
    const OneRingBasis& basis() const noexcept { return basis_; }
    const Eigen::SparseMatrix<double>& laplacian() const noexcept { return laplacian_; }
    /// One pass of 1-ring averaging (row-stochastic: (S T)_i = (T_i + sum_j T_j) / (m + 1)), the smoothing of the
    /// transforms; it depends on the topology only, so it is built once here.
    const Eigen::SparseMatrix<double, Eigen::RowMajor>& ringAveraging() const noexcept { return averaging_; }

  private:
    Positions neutral_;
    OneRings rings_;
    OneRingBasis basis_;
    Eigen::SparseMatrix<double> laplacian_;
    Eigen::SparseMatrix<double, Eigen::RowMajor> averaging_;
};

/// Everything of a transfer that depends on the source alone: every shape's per-vertex transforms T_i, smoothed.
/// Computed once per source and shape set and reused for every target (a batch over many targets, or a target
/// refitted), so a further target costs only its right-hand sides and the back-substitution.
class SourceTransforms {
  public:
    /// `smoothingPasses` must equal the DeviationTransferOptions::transformSmoothing of the transfers it is used with.
    /// @throws InvalidInput when a shape's size differs from the source neutral's, a coordinate is non-finite, or
    ///         smoothingPasses is negative.
    SourceTransforms(const TransferSource& source, std::span<const Positions> sourceShapes, int smoothingPasses,
                     unsigned threads = 0);

    std::size_t shapeCount() const noexcept { return shapeCount_; }
    std::size_t vertexCount() const noexcept { return vertexCount_; }
    int smoothingPasses() const noexcept { return smoothingPasses_; }
    /// Shape k's smoothed deviations T_i - I: vertexCount() rows of 9 floats, column-major (single precision, as the
    /// transfer smooths them; see DeviationTransferOptions::transformSmoothing). A copy: they are kept the way the
    /// transfer reads them, several shapes side by side.
    /// @throws InvalidInput when k >= shapeCount().
    std::vector<float> deviations(std::size_t k) const;

  private:
    friend class DeviationTransfer;

    std::size_t vertexCount_ = 0;
    int smoothingPasses_ = 0;
    std::size_t shapeCount_ = 0;
    /// Batch b holds shapes batchFirst_[b] .. batchFirst_[b + 1], smoothed together in tables_[b] (rows of
    /// deltaRowWidth(count) floats: solver/transfer/src/delta_smoothing.hpp).
    std::vector<std::size_t> batchFirst_;
    std::vector<std::vector<float>> tables_;
};

struct TransferResult {
    std::vector<Positions> displacements; ///< D_k = x^k - v^t per source shape, n x 3, target units
    double solveResidual = 0.0;           ///< largest relative residual of the normal equations over all columns
    double pivotRatio = 0.0;              ///< of the factorisation (PrefactoredSolver::pivotRatio)
};

class DeviationTransfer {
  public:
    /// Builds and factors the system for one conformed target (template topology, target units and pose). With a
    /// `cache`, a matrix equal to the one it factored last (same template triangles and anchors, uniform weights, no
    /// normal term) takes that factorisation instead of factoring again (facsmap/transfer/transfer_cache.hpp).
    /// @throws InvalidInput on non-finite positions, bad triangles or an anchor index out of range;
    ///         SolverError when the system is singular (for example no anchor on some connected component).
    DeviationTransfer(const Positions& targetNeutral, std::span<const Triangle> triangles,
                      std::span<const std::uint32_t> anchors, const DeviationTransferOptions& options = {},
                      FactorCache* cache = nullptr);
    ~DeviationTransfer();
    DeviationTransfer(DeviationTransfer&&) noexcept;
    DeviationTransfer& operator=(DeviationTransfer&&) noexcept;

    /// D_k for every source shape (same topology as the target's template), all solved in one back-substitution.
    /// @throws InvalidInput when a shape's vertex count differs from the template's or a coordinate is non-finite;
    ///         SolverError when the solve fails.
    TransferResult transfer(const TransferSource& source, std::span<const Positions> sourceShapes) const;
    /// The same with the source's transforms prepared once (SourceTransforms built from the same source and shapes).
    /// @throws InvalidInput as above, and when `transforms` does not match the shapes or the options' smoothing.
    TransferResult transfer(const TransferSource& source, const SourceTransforms& transforms,
                            std::span<const Positions> sourceShapes) const;
    /// Convenience: prepares the source neutral and transfers.
    TransferResult transfer(const Positions& sourceNeutral, std::span<const Positions> sourceShapes) const;

    const PrefactoredSolver& solver() const;
    std::size_t vertexCount() const noexcept;
    const std::vector<Triangle>& triangles() const noexcept;

  private:
    struct System;
    TransferResult run(const TransferSource& source, const SourceTransforms* transforms,
                       std::span<const Positions> sourceShapes) const;
    std::unique_ptr<System> system_;
};

} // namespace facsmap
