#include "facsmap/transfer/deviation_transfer.hpp"

#include "facsmap/core/error.hpp"

#include "delta_smoothing.hpp"
#include "one_ring_lanes.hpp"
#include "facsmap/core/detail/parallel_for.hpp"
#include "facsmap/numerics/detail/vector_lanes.hpp"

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

// Consecutive groups of `jobs` AUs smoothed in one table: at most kMaxSmoothedTogether each, a multiple of the
// workers in number and of equal size within one, so every worker gets the same share of AUs.
struct Batches {
    std::size_t count = 0;
    std::size_t base = 0;  // AUs in each batch...
    std::size_t extra = 0; // ...plus one in the first `extra`
    std::size_t first(std::size_t b) const { return b * base + std::min(b, extra); }
    std::size_t size(std::size_t b) const { return base + (b < extra ? 1 : 0); }
};

Batches batchesOf(std::size_t jobs, unsigned workers) {
    Batches batches;
    if (jobs == 0) {
        return batches;
    }
    const std::size_t perRound = std::max<std::size_t>(workers, 1) * detail::kMaxSmoothedTogether;
    const std::size_t rounds = (jobs + perRound - 1) / perRound;
    batches.count = std::min(jobs, std::max<std::size_t>(workers, 1) * rounds);
    batches.base = jobs / batches.count;
    batches.extra = jobs % batches.count;
    return batches;
}

// Batch b holds AUs firsts[b] .. firsts[b + 1] of the `jobs`.
std::vector<std::size_t> firstsOf(const Batches& batches, std::size_t jobs) {
    std::vector<std::size_t> firsts(batches.count + 1, jobs);
    for (std::size_t b = 0; b < batches.count; ++b) firsts[b] = batches.first(b);
    return firsts;
}

// Per-worker scratch of the transform fit and smoothing for one batch.
struct DeltaScratch {
    detail::FitWorkspace fit;
    std::vector<float> partner;

    // For batches of at most `shapes` AUs.
    DeltaScratch(std::size_t vertices, int passes, std::size_t shapes)
        : partner(passes > 0 ? detail::deltaRowWidth(shapes) * vertices : 0) {}
};

// Delta = T - I of `shapes` into `deltas` (vertex-major rows of detail::deltaRowWidth(shapes) floats: the 9 entries
// of the column-major 3x3 one after the other, each with the shapes side by side, then zero padding), smoothed
// `passes` times. Entry c of shape a at vertex i is deltas[i * width + c * shapes + a].
void smoothedDeltas(const TransferSource& source, int passes, std::span<const Positions> shapes, float* deltas,
                    DeltaScratch& scratch) {
    const auto n = static_cast<std::size_t>(source.neutral().rows());
    const std::size_t width = detail::deltaRowWidth(shapes.size());
    for (std::size_t i = 0; i < n; ++i) {
        std::fill(deltas + i * width + 9 * shapes.size(), deltas + (i + 1) * width, 0.0f);
    }
    for (std::size_t first = 0; first < shapes.size(); first += detail::kFitLanes) {
        const Positions* group[detail::kFitLanes];
        const std::size_t count = std::min(detail::kFitLanes, shapes.size() - first);
        for (std::size_t a = 0; a < count; ++a) group[a] = &shapes[first + a];
        detail::fitDeviations(source.basis(), std::span<const Positions* const>(group, count), deltas + first, width,
                              shapes.size(), scratch.fit);
    }
    if (passes > 0) {
        detail::smoothDeltas(source.ringAveraging(), shapes.size(), passes, deltas, scratch.partner.data());
    }
}

// The edge term's part of A^T b for one AU, gathered per vertex. The energy's edge targets are, per directed ring
// edge (i, j), r_ij = Delta_i l_ij + (u_i - u_j) with l_ji = -l_ij (see run()); row i of A^T b takes w_ij r_ij from
// its own edges and -w_ji r_ji from its neighbours', together
//   b_i = Delta_i L_i + sum_j (w_ji Delta_j l_ij - W_ij u_j) + (sum_j W_ij) u_i,
// with L_i = sum_j w_ij l_ij and W_ij = w_ij + w_ji. Gathered, every row is summed in registers and stored once;
// the scatter it replaces loaded and stored two rows per edge.
struct EdgeGather {
    Positions vertexLever;  // L_i
    Positions reverseLever; // w_ji l_ij per directed edge (i, j)
};

// Where one AU's Delta_i is in a batch table: entry c of vertex i at table[i * stride + c * component].
struct DeltaView {
    const float* table = nullptr;
    std::size_t stride = 9;
    std::size_t component = 1;
    float at(std::size_t i, int c) const { return table[i * stride + static_cast<std::size_t>(c) * component]; }
};

// What the gather reads besides the Delta table; see EdgeGather.
struct GatherInputs {
    std::size_t n = 0;
    const std::uint32_t* offsets = nullptr;
    const std::uint32_t* flat = nullptr;
    const double* vertexLever = nullptr;  // 3 per vertex
    const double* reverseLever = nullptr; // 3 per directed edge
    const double* pairWeight = nullptr;
    const double* pairWeightSum = nullptr;
};

// The edge term's b (before the factor M) of a batch's `count` AUs, one AU per lane: lanes 4h..4h+3 of entry c of
// vertex i are the table's floats at i * width + c * count + 4h (the rows' padding keeps the last read inside the
// row; lanes past `count` compute on neighbouring entries and are not stored). In residual mode u holds the AUs'
// displacements, lane l of coordinate r of vertex i at u[(3 i + r) * 4 Halves + l] (nullptr in plain mode). AU a's
// b goes to columns 3a..3a+2 of `out` (n rows per column). Each lane's sums are taken in one fixed order whatever
// shares the batch.
template <int Halves> FACSMAP_AVX2_CLONES void gatherRightHandSides(const GatherInputs& in, const float* table,
                                                                    std::size_t width, std::size_t count,
                                                                    const double* u, double* out) {
    using detail::Doubles4;
    // Entry c of a row as doubles, 4 lanes per half. Element by element: GCC 12 makes that one vcvtps2pd from
    // memory per half, while __builtin_convertvector went through the stack two lanes at a time.
    const auto load = [count](const float* row, Doubles4(&d)[9][Halves]) __attribute__((always_inline)) {
        for (std::size_t c = 0; c < 9; ++c) {
            for (int h = 0; h < Halves; ++h) {
                const float* f = row + c * count + 4 * static_cast<std::size_t>(h);
                d[c][h] = Doubles4{f[0], f[1], f[2], f[3]};
            }
        }
    };
    for (std::size_t i = 0; i < in.n; ++i) {
        Doubles4 d[9][Halves];
        load(table + i * width, d);
        const double* l = in.vertexLever + 3 * i;
        Doubles4 sum[3][Halves];
        for (int r = 0; r < 3; ++r) {
            for (int h = 0; h < Halves; ++h) sum[r][h] = d[r][h] * l[0] + d[3 + r][h] * l[1] + d[6 + r][h] * l[2];
        }
        if (u != nullptr) {
            for (int r = 0; r < 3; ++r) {
                for (int h = 0; h < Halves; ++h) {
                    Doubles4 ui;
                    detail::loadLanes(ui, u + (3 * i + static_cast<std::size_t>(r)) * 4 * Halves + 4 * h);
                    sum[r][h] += in.pairWeightSum[i] * ui;
                }
            }
        }
        for (std::uint32_t e = in.offsets[i]; e < in.offsets[i + 1]; ++e) {
            const std::size_t j = in.flat[e];
            load(table + j * width, d);
            const double* lever = in.reverseLever + 3 * static_cast<std::size_t>(e);
            for (int r = 0; r < 3; ++r) {
                for (int h = 0; h < Halves; ++h) {
                    sum[r][h] += d[r][h] * lever[0] + d[3 + r][h] * lever[1] + d[6 + r][h] * lever[2];
                }
            }
            if (u != nullptr) {
                for (int r = 0; r < 3; ++r) {
                    for (int h = 0; h < Halves; ++h) {
                        Doubles4 uj;
                        detail::loadLanes(uj, u + (3 * j + static_cast<std::size_t>(r)) * 4 * Halves + 4 * h);
                        sum[r][h] -= in.pairWeight[e] * uj;
                    }
                }
            }
        }
        for (std::size_t a = 0; a < count; ++a) {
            for (std::size_t r = 0; r < 3; ++r) out[(3 * a + r) * in.n + i] = sum[r][a / 4][a % 4];
        }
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
      shapeCount_(sourceShapes.size()) {
    if (smoothingPasses < 0) {
        throw InvalidInput("SourceTransforms: negative smoothing passes");
    }
    for (std::size_t k = 0; k < sourceShapes.size(); ++k) {
        checkPositions(sourceShapes[k], vertexCount_, "SourceTransforms: source shape " + std::to_string(k));
    }
    const unsigned workers = workerCount(threads, sourceShapes.size());
    const Batches batches = batchesOf(sourceShapes.size(), workers);
    batchFirst_ = firstsOf(batches, sourceShapes.size());
    tables_.resize(batches.count);
    std::vector<DeltaScratch> scratch(std::min<std::size_t>(workers, batches.count),
                                      DeltaScratch(vertexCount_, smoothingPasses, batches.size(0)));
    detail::parallelForStrided(batches.count, scratch.size(), [&](unsigned worker, std::size_t b) {
        const std::size_t count = batches.size(b);
        tables_[b].resize(detail::deltaRowWidth(count) * vertexCount_);
        smoothedDeltas(source, smoothingPasses, sourceShapes.subspan(batches.first(b), count), tables_[b].data(),
                       scratch[worker]);
    });
}

std::vector<float> SourceTransforms::deviations(std::size_t k) const {
    if (k >= shapeCount_) {
        throw InvalidInput("SourceTransforms::deviations: shape " + std::to_string(k) + " of " +
                           std::to_string(shapeCount_));
    }
    const std::size_t b =
        static_cast<std::size_t>(std::upper_bound(batchFirst_.begin(), batchFirst_.end(), k) - batchFirst_.begin()) - 1;
    const std::size_t count = batchFirst_[b + 1] - batchFirst_[b];
    const DeltaView view{tables_[b].data() + (k - batchFirst_[b]), detail::deltaRowWidth(count), count};
    std::vector<float> own(9 * vertexCount_);
    for (std::size_t i = 0; i < vertexCount_; ++i) {
        for (int c = 0; c < 9; ++c) own[9 * i + static_cast<std::size_t>(c)] = view.at(i, c);
    }
    return own;
}

namespace {

// What run() computes once for every AU: the edge term's levers as the gather reads them (see EdgeGather) and the
// normal term's lever (empty without that term).
struct Levers {
    EdgeGather gather;
    Positions normal;
};

// The batches of AUs of one run: batch b holds AUs firsts[b] .. firsts[b + 1]; with `tables`, their smoothed Delta
// tables as SourceTransforms prepared them (else run() smooths them itself).
struct PreparedBatches {
    std::vector<std::size_t> firsts;
    const std::vector<std::vector<float>>* tables = nullptr;
};

// The right-hand sides of every AU, three columns each: the edge term's (with the factor M) and the curvature-normal
// term's, kept apart because the edge-length refinement changes the edge targets only (no columns without it).
struct RightHandSides {
    Eigen::MatrixXd edge;
    Eigen::MatrixXd normal;
};

// u = source shape - source neutral of the `count` AUs from `first`, lane a of coordinate r of vertex i at
// u[(3 i + r) * lanes + a] (lanes past `count` zero).
void fillDisplacements(const Positions& v, std::span<const Positions> sourceShapes, std::size_t first,
                       std::size_t count, std::size_t lanes, double* u) {
    const auto n = static_cast<std::size_t>(v.rows());
    for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t r = 0; r < 3; ++r) {
            for (std::size_t a = 0; a < lanes; ++a) {
                const auto row = static_cast<Eigen::Index>(i);
                const auto col = static_cast<Eigen::Index>(r);
                u[(3 * i + r) * lanes + a] = a < count ? sourceShapes[first + a](row, col) - v(row, col) : 0.0;
            }
        }
    }
}

} // namespace

struct DeviationTransfer::System {
    std::size_t n = 0;
    std::vector<Triangle> triangles;
    DeviationTransferOptions options;
    Positions neutral;                     // v^t
    OneRings rings;                        // target 1-rings (must equal the source's: same template topology)
    std::vector<double> weights;           // w_ij per directed ring edge, in ring order
    Positions targetEdges;                 // e^t_ij per directed ring edge
    Positions targetEdgesInSource;         // M^-1 e^t_ij
    Eigen::SparseMatrix<double> laplacian; // L_t
    Positions targetDelta;                 // L_t v^t
    Positions targetDeltaInSource;         // M^-1 L_t v^t
    Eigen::Matrix3d toTarget;
    Eigen::Matrix3d toSource;
    std::shared_ptr<const PrefactoredSolver> solver; // shared between targets through a TransferCache
    // For the right-hand side gathered per vertex (see EdgeGather): per directed ring edge (i, j) the weight w_ji
    // of (j, i) and W_ij = w_ij + w_ji, and per vertex sum_j W_ij.
    std::vector<double> reverseWeight;
    std::vector<double> pairWeight;
    std::vector<double> pairWeightSum;

    // The steps of DeviationTransfer::run, in order.
    void checkSource(const TransferSource& source, std::span<const Positions> sourceShapes) const;
    Levers leversFor(const TransferSource& source) const;
    RightHandSides rightHandSides(const TransferSource& source, const Levers& levers,
                                  std::span<const Positions> sourceShapes, const PreparedBatches& batches) const;
    void batchRightHandSides(const TransferSource& source, const Levers& levers,
                             std::span<const Positions> sourceShapes, std::size_t first, std::size_t count,
                             const float* table, double* u, RightHandSides& out) const;
    Eigen::MatrixXd edgeLengthRightHandSides(const TransferSource& source, std::span<const Positions> sourceShapes,
                                             const Eigen::MatrixXd& solution, unsigned threads) const;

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
                                     std::span<const std::uint32_t> anchors, const DeviationTransferOptions& options,
                                     FactorCache* cache)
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
        }
    }
    s.targetEdgesInSource = s.targetEdges * s.toSource.transpose();
    s.reverseWeight.resize(edges);
    s.pairWeight.resize(edges);
    s.pairWeightSum.assign(s.n, 0.0);
    for (std::size_t i = 0; i < s.n; ++i) {
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            const std::uint32_t j = flat[e];
            const std::uint32_t* ringOfJ = flat.data() + offsets[j];
            const auto* back = std::find(ringOfJ, flat.data() + offsets[j + 1], static_cast<std::uint32_t>(i));
            if (back == flat.data() + offsets[j + 1]) {
                throw InvalidInput("DeviationTransfer: the triangles give non-symmetric 1-rings");
            }
            s.reverseWeight[e] = s.weights[static_cast<std::size_t>(back - flat.data())];
            s.pairWeight[e] = s.weights[e] + s.reverseWeight[e];
            s.pairWeightSum[i] += s.pairWeight[e];
        }
    }
    // The edge term's matrix, sum over directed ring edges (i, j) of w_ij (e_i - e_j)(e_i - e_j)^T plus the
    // anchors: A_ij = -W_ij off the diagonal, A_ii = sum_j W_ij + the anchor weight. Built column by column from the
    // rings (a column is vertex i and its ring, rows ascending) instead of 4 triplets per edge: a fifth of the
    // per-target setup went into assembling and sorting them.
    std::vector<double> anchorSum(s.n, 0.0);
    for (std::uint32_t a : anchors) anchorSum[a] += options.anchorWeight;
    const auto size = static_cast<Eigen::Index>(s.n);
    Eigen::SparseMatrix<double> matrix(size, size);
    matrix.resizeNonZeros(static_cast<Eigen::Index>(edges + s.n));
    std::vector<std::pair<std::uint32_t, double>> column;
    int next = 0;
    for (std::size_t i = 0; i < s.n; ++i) {
        column.assign(1, {static_cast<std::uint32_t>(i), s.pairWeightSum[i] + anchorSum[i]});
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) column.emplace_back(flat[e], -s.pairWeight[e]);
        std::sort(column.begin(), column.end());
        matrix.outerIndexPtr()[i] = next;
        for (const auto& [row, value] : column) {
            matrix.innerIndexPtr()[next] = static_cast<int>(row);
            matrix.valuePtr()[next++] = value;
        }
    }
    matrix.outerIndexPtr()[s.n] = next;
    if (options.normalWeight > 0.0) {
        const Eigen::SparseMatrix<double> bilaplacian = s.laplacian.transpose() * s.laplacian;
        matrix += options.normalWeight * bilaplacian;
    }
    s.solver = cache != nullptr ? cache->factor(matrix, options.solverBackend)
                                : std::make_shared<const PrefactoredSolver>(matrix, options.solverBackend);
}

DeviationTransfer::~DeviationTransfer() = default;
DeviationTransfer::DeviationTransfer(DeviationTransfer&&) noexcept = default;
DeviationTransfer& DeviationTransfer::operator=(DeviationTransfer&&) noexcept = default;

const PrefactoredSolver& DeviationTransfer::solver() const { return *system_->solver; }
std::size_t DeviationTransfer::vertexCount() const noexcept { return system_->n; }
const std::vector<Triangle>& DeviationTransfer::triangles() const noexcept { return system_->triangles; }

TransferResult DeviationTransfer::transfer(const Positions& sourceNeutral,
                                           std::span<const Positions> sourceShapes) const {
    checkPositions(sourceNeutral, system_->n, "DeviationTransfer::transfer: source neutral");
    const TransferSource source(sourceNeutral, system_->triangles, system_->options.oneRing);
    return transfer(source, sourceShapes);
}

TransferResult DeviationTransfer::transfer(const TransferSource& source,
                                           std::span<const Positions> sourceShapes) const {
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

void DeviationTransfer::System::checkSource(const TransferSource& source,
                                            std::span<const Positions> sourceShapes) const {
    checkPositions(source.neutral(), n, "DeviationTransfer::transfer: source neutral");
    if (source.rings().offsets() != rings.offsets() || source.rings().flatNeighbours() != rings.flatNeighbours()) {
        throw InvalidInput("DeviationTransfer::transfer: source and target template topologies differ");
    }
    for (std::size_t k = 0; k < sourceShapes.size(); ++k) {
        checkPositions(sourceShapes[k], n, "DeviationTransfer::transfer: source shape " + std::to_string(k));
    }
}

// Written with T = I + Delta, the edge target M (T local + carried) - e^t is exactly
//   r_ij = M (Delta_i lever_ij + (u_i - u_j)),   u = source shape - source neutral,
// where lever_ij = M^-1 e^t_ij - e_ij (Plain: M^-1 e^t_ij and no u term) does not depend on the AU. The
// expanded form only cancels terms that are equal in exact arithmetic, and it is zero wherever the source ring
// did not move, without a cancellation of nearly equal vectors. The normal term is the same with delta for e.
Levers DeviationTransfer::System::leversFor(const TransferSource& source) const {
    const bool residual = options.mode == TransferMode::Residual;
    const auto& offsets = rings.offsets();
    const auto& flat = rings.flatNeighbours();
    const Positions& v = source.neutral();
    Positions lever(static_cast<Eigen::Index>(flat.size()), 3);
    for (std::size_t i = 0; i < n; ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            lever.row(e) = targetEdgesInSource.row(e);
            if (residual) lever.row(e) -= v.row(row) - v.row(flat[e]);
        }
    }
    Levers levers;
    EdgeGather& gather = levers.gather;
    gather.vertexLever = Positions::Zero(static_cast<Eigen::Index>(n), 3);
    gather.reverseLever.resize(static_cast<Eigen::Index>(flat.size()), 3);
    for (std::size_t i = 0; i < n; ++i) {
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            gather.vertexLever.row(static_cast<Eigen::Index>(i)) += weights[e] * lever.row(e);
            gather.reverseLever.row(e) = reverseWeight[e] * lever.row(e);
        }
    }
    if (options.normalWeight != 0.0) {
        levers.normal = targetDeltaInSource;
        if (residual) levers.normal -= source.laplacian() * v;
    }
    return levers;
}

RightHandSides DeviationTransfer::System::rightHandSides(const TransferSource& source, const Levers& levers,
                                                         std::span<const Positions> sourceShapes,
                                                         const PreparedBatches& batches) const {
    const std::size_t shapes = sourceShapes.size();
    const auto size = static_cast<Eigen::Index>(n);
    const bool residual = options.mode == TransferMode::Residual;
    RightHandSides out;
    out.edge.resize(size, static_cast<Eigen::Index>(3 * shapes));
    out.normal.resize(options.normalWeight != 0.0 ? size : 0, static_cast<Eigen::Index>(3 * shapes));
    const unsigned threads = workerCount(options.threads, shapes);
    const bool prepared = batches.tables != nullptr;
    const std::vector<std::size_t>& firsts = batches.firsts;
    const std::size_t batchCount = firsts.size() - 1;
    std::size_t largest = 0;
    for (std::size_t b = 0; b < batchCount; ++b) largest = std::max(largest, firsts[b + 1] - firsts[b]);
    const std::size_t workers = std::min<std::size_t>(threads, batchCount);
    // Per worker: a batch's smoothed Delta table, its scratch and its AUs' displacements, reused from batch to batch
    // so they stay in cache and are not faulted in again.
    std::vector<DeltaScratch> scratch(prepared ? 0 : workers, DeltaScratch(n, options.transformSmoothing, largest));
    std::vector<std::vector<float>> tables(prepared ? 0 : workers,
                                           std::vector<float>(detail::deltaRowWidth(largest) * n));
    std::vector<std::vector<double>> displacements(workers, std::vector<double>(residual ? 3 * 8 * n : 0));
    detail::parallelForStrided(batchCount, workers, [&](unsigned worker, std::size_t batch) {
        const std::size_t first = firsts[batch];
        const std::size_t count = firsts[batch + 1] - first;
        if (!prepared) {
            smoothedDeltas(source, options.transformSmoothing, sourceShapes.subspan(first, count),
                           tables[worker].data(), scratch[worker]);
        }
        const float* table = prepared ? (*batches.tables)[batch].data() : tables[worker].data();
        batchRightHandSides(source, levers, sourceShapes, first, count, table, displacements[worker].data(), out);
    });
    return out;
}

// The columns of the `count` AUs from `first` in `out`, from their smoothed Delta `table`; `u` is scratch for their
// displacements (residual mode).
void DeviationTransfer::System::batchRightHandSides(const TransferSource& source, const Levers& levers,
                                                    std::span<const Positions> sourceShapes, std::size_t first,
                                                    std::size_t count, const float* table, double* u,
                                                    RightHandSides& out) const {
    const bool residual = options.mode == TransferMode::Residual;
    const bool normalTerm = options.normalWeight != 0.0;
    const Positions& v = source.neutral();
    const Eigen::Matrix3d& M = toTarget;
    const auto size = static_cast<Eigen::Index>(n);
    const std::size_t width = detail::deltaRowWidth(count);
    const GatherInputs gatherInputs{n,
                                    rings.offsets().data(),
                                    rings.flatNeighbours().data(),
                                    levers.gather.vertexLever.data(),
                                    levers.gather.reverseLever.data(),
                                    pairWeight.data(),
                                    pairWeightSum.data()};
    // The gather's 4-lane halves, and u = source shape - source neutral for them, the batch's AUs side by side
    // (lanes past `count` zero).
    static_assert(detail::kMaxSmoothedTogether <= 8, "the gather has at most two 4-lane halves");
    const int halves = count > 4 ? 2 : 1;
    const std::size_t lanes = 4 * static_cast<std::size_t>(halves);
    if (residual) fillDisplacements(v, sourceShapes, first, count, lanes, u);
    // Every edge target carries the factor M, so the sums are taken without it and M is applied once per vertex
    // at the end.
    double* rhs = out.edge.data() + static_cast<std::ptrdiff_t>(3 * first * n);
    if (halves == 2) {
        gatherRightHandSides<2>(gatherInputs, table, width, count, residual ? u : nullptr, rhs);
    } else {
        gatherRightHandSides<1>(gatherInputs, table, width, count, residual ? u : nullptr, rhs);
    }
    for (std::size_t k = first; k < first + count; ++k) {
        const auto columns = static_cast<Eigen::Index>(3 * k);
        if (!M.isIdentity(0.0)) {
            out.edge.middleCols(columns, 3) = out.edge.middleCols(columns, 3) * M.transpose();
        }
        if (normalTerm) {
            const DeltaView delta{table + (k - first), width, count};
            Positions normalTargets(size, 3);
            const Positions deformedDelta =
                residual ? Positions(source.laplacian() * (sourceShapes[k] - v)) : Positions();
            for (std::size_t i = 0; i < n; ++i) {
                const auto row = static_cast<Eigen::Index>(i);
                double entries[9];
                for (int c = 0; c < 9; ++c) entries[c] = delta.at(i, c);
                Eigen::Vector3d local = Eigen::Map<const Eigen::Matrix3d>(entries) * levers.normal.row(row).transpose();
                if (residual) local += deformedDelta.row(row).transpose();
                normalTargets.row(row) = (M * local).transpose();
            }
            out.normal.middleCols(columns, 3) = options.normalWeight * (laplacian.transpose() * normalTargets);
        }
    }
}

// Local step of the edge-length refinement: every ring edge keeps the direction the current solution gives it and
// takes the length the source strain asks for, |e^t| |e~| / |e|; the edge term's right-hand sides of those targets.
Eigen::MatrixXd DeviationTransfer::System::edgeLengthRightHandSides(const TransferSource& source,
                                                                    std::span<const Positions> sourceShapes,
                                                                    const Eigen::MatrixXd& solution,
                                                                    unsigned threads) const {
    const auto& offsets = rings.offsets();
    const auto& flat = rings.flatNeighbours();
    const Positions& v = source.neutral();
    Eigen::MatrixXd refined(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(3 * sourceShapes.size()));
    detail::parallelForStrided(sourceShapes.size(), threads, [&](unsigned, std::size_t k) {
        const Positions& deformed = sourceShapes[k];
        const Positions displacement = solution.middleCols(static_cast<Eigen::Index>(3 * k), 3);
        const Positions x = neutral + displacement;
        Positions edgeTargets(static_cast<Eigen::Index>(flat.size()), 3);
        for (std::size_t i = 0; i < n; ++i) {
            const auto row = static_cast<Eigen::Index>(i);
            for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
                const std::uint32_t j = flat[e];
                const double before = (v.row(row) - v.row(j)).norm();
                const double after = (deformed.row(row) - deformed.row(j)).norm();
                const double length = targetEdges.row(e).norm() * (before > 0.0 ? after / before : 1.0);
                Eigen::RowVector3d direction = x.row(row) - x.row(j);
                const double current = direction.norm();
                direction = current > 0.0 ? Eigen::RowVector3d(direction / current) : Eigen::RowVector3d::Zero();
                edgeTargets.row(e) = length * direction - targetEdges.row(e);
            }
        }
        refined.middleCols(static_cast<Eigen::Index>(3 * k), 3) = edgeRightHandSide(edgeTargets);
    });
    return refined;
}

TransferResult DeviationTransfer::run(const TransferSource& source, const SourceTransforms* transforms,
                                      std::span<const Positions> sourceShapes) const {
    const System& s = *system_;
    s.checkSource(source, sourceShapes);
    TransferResult result;
    const std::size_t shapes = sourceShapes.size();
    if (shapes == 0) {
        return result;
    }
    const bool normalTerm = s.options.normalWeight != 0.0;
    const Levers levers = s.leversFor(source);
    // The batches of AUs: the prepared ones as SourceTransforms made them, else batchesOf's for these workers.
    const unsigned threads = workerCount(s.options.threads, shapes);
    const PreparedBatches batches = transforms != nullptr
                                        ? PreparedBatches{transforms->batchFirst_, &transforms->tables_}
                                        : PreparedBatches{firstsOf(batchesOf(shapes, threads), shapes), nullptr};
    RightHandSides parts = s.rightHandSides(source, levers, sourceShapes, batches);
    Eigen::MatrixXd rhs = std::move(parts.edge);
    if (normalTerm) {
        rhs += parts.normal;
    }
    Eigen::MatrixXd solution = s.solver->solve(rhs, s.options.threads);
    for (int iteration = 0; iteration < s.options.edgeLengthIterations; ++iteration) {
        // Global step of the refinement: the same factorised system.
        const Eigen::MatrixXd refined = s.edgeLengthRightHandSides(source, sourceShapes, solution, threads);
        rhs = normalTerm ? Eigen::MatrixXd(refined + parts.normal) : refined;
        solution = s.solver->solve(rhs, s.options.threads);
    }
    result.solveResidual = s.solver->residual(solution, rhs, s.options.threads);
    result.pivotRatio = s.solver->pivotRatio();
    result.displacements.reserve(shapes);
    for (std::size_t k = 0; k < shapes; ++k) {
        result.displacements.emplace_back(solution.middleCols(static_cast<Eigen::Index>(3 * k), 3));
    }
    return result;
}

} // namespace facsmap
