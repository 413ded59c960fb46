#include "facsmap/transfer/one_ring_transform.hpp"

#include "facsmap/core/error.hpp"

#include "one_ring_lanes.hpp"
#include "facsmap/numerics/detail/vector_lanes.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace facsmap {
namespace {

void checkShape(const Positions& positions, const OneRings& rings, const char* what) {
    if (static_cast<std::size_t>(positions.rows()) != rings.vertexCount()) {
        throw InvalidInput(std::string(what) + ": " + std::to_string(positions.rows()) +
                           " vertices, the 1-rings have " + std::to_string(rings.vertexCount()));
    }
    if (!positions.allFinite()) {
        throw InvalidInput(std::string(what) + ": non-finite coordinate");
    }
}

} // namespace

namespace {

// The fit is written once, for L lanes of doubles (one shape per lane); L = 1 is the scalar fit. Lane ops are
// plain IEEE ones; selects replace the scalar fit's branches, computing both sides and keeping the one the branch
// would take, so every lane's numbers are the scalar ones. Everything is forced inline so that the AVX2 clone of the
// 4-lane entry point compiles all of it for AVX2.
#define FACSMAP_LANE_INLINE [[gnu::always_inline]] inline

template <int L> struct Lanes;
template <> struct Lanes<1> {
    typedef double V __attribute__((vector_size(8)));
    typedef long long M __attribute__((vector_size(8)));
};
template <> struct Lanes<4> {
    typedef double V __attribute__((vector_size(32)));
    typedef long long M __attribute__((vector_size(32)));
};

// x in every lane (a loop, not V{} + x: 0 + -0 is +0).
template <int L> FACSMAP_LANE_INLINE typename Lanes<L>::V broadcast(double x) {
    typename Lanes<L>::V v;
    for (int l = 0; l < L; ++l) v[l] = x;
    return v;
}

// Vectorised where the file is built without errno for sqrt (the arguments are sums of squares, never negative).
template <int L> FACSMAP_LANE_INLINE typename Lanes<L>::V sqrtLanes(typename Lanes<L>::V x) {
    typename Lanes<L>::V r;
    for (int l = 0; l < L; ++l) r[l] = __builtin_sqrt(x[l]);
    return r;
}

// Lane l set where bit l of `bits` is.
template <int L> FACSMAP_LANE_INLINE typename Lanes<L>::M maskOf(std::uint8_t bits) {
    typename Lanes<L>::M m;
    for (int l = 0; l < L; ++l) m[l] = ((bits >> l) & 1) != 0 ? -1 : 0;
    return m;
}

template <class V> FACSMAP_LANE_INLINE V dot3(const V* x, const V* y) {
    return x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
}

// What one pass over the triangles sums per vertex, kSums lanes-vectors apart: the mixed Voronoi area, the cotangent
// sum of the edges (2 A H) and the area-weighted normal (unnormalised).
constexpr std::size_t kArea = 0;
constexpr std::size_t kCurvature = 1;
constexpr std::size_t kNormal = 4;
constexpr std::size_t kSums = 7;

// The per-AU pass: what discrete_geometry computes in three (mixedVoronoiAreas, meanCurvatureNormals,
// vertexNormals), with the same formulas in one pass: each corner's cotangent is computed once instead of twice,
// and every corner's sine is the triangle's |cross product| (twice its area), one square root per triangle.
// `q` holds 3 vectors per vertex, `sums` kSums per vertex, zero on entry. Where `wanted` is given, only triangles
// with a corner v of wanted[v] != 0 are summed (the rows of other vertices are left incomplete).
template <int L>
FACSMAP_LANE_INLINE void accumulateTriangleSums(const typename Lanes<L>::V* q, std::span<const Triangle> triangles,
                                                typename Lanes<L>::V* sums, const std::uint8_t* wanted) {
    using V = typename Lanes<L>::V;
    using M = typename Lanes<L>::M;
    const V maxCotangent = broadcast<L>(CotangentOptions{}.maxCotangent);
    const V zero = broadcast<L>(0.0);
    for (const Triangle& tri : triangles) {
        if (wanted != nullptr && wanted[tri[0]] == 0 && wanted[tri[1]] == 0 && wanted[tri[2]] == 0) {
            continue;
        }
        const V* p[3] = {q + 3 * static_cast<std::size_t>(tri[0]), q + 3 * static_cast<std::size_t>(tri[1]),
                         q + 3 * static_cast<std::size_t>(tri[2])};
        // side[c] = p[c+1] - p[c]; the corner at p[c] sees u = side[c] and w = -side[c+2].
        V side[3][3];
        for (int c = 0; c < 3; ++c) {
            for (int k = 0; k < 3; ++k) side[c][k] = p[(c + 1) % 3][k] - p[c][k];
        }
        // side[0] x -side[2]: the same vector (twice the area along the normal) at every corner.
        const V crossed[3] = {side[0][2] * side[2][1] - side[0][1] * side[2][2],
                              side[0][0] * side[2][2] - side[0][2] * side[2][0],
                              side[0][1] * side[2][0] - side[0][0] * side[2][1]};
        for (std::uint32_t v : tri) {
            V* normal = sums + kSums * v + kNormal;
            for (int k = 0; k < 3; ++k) normal[k] += crossed[k];
        }
        const V twiceArea = sqrtLanes<L>(dot3(crossed, crossed));
        const V area = 0.5 * twiceArea;
        const V length2[3] = {dot3(side[0], side[0]), dot3(side[1], side[1]), dot3(side[2], side[2])};
        // std::max({a, b, c}): the first of the largest.
        V scale = length2[0];
        for (int c = 1; c < 3; ++c) scale = scale < length2[c] ? length2[c] : scale;
        const M degenerate = area <= 1e-12 * scale;
        // Every corner's sine is twiceArea: one division for the three cotangents; a degenerate corner (sine <=
        // 1e-300, inverse 0) gets +-max, the rest cosine / sine clamped to [-max, max] (discrete_geometry's rule).
        const V inverseSine = twiceArea > 1e-300 ? 1.0 / twiceArea : zero;
        V cot[3];
        M obtuseAt[3];
        for (int c = 0; c < 3; ++c) {
            const V* u = side[c];
            const V* w = side[(c + 2) % 3]; // negated: cos = -u.w
            const V cosine = -dot3(u, w);
            const V ratio = cosine * inverseSine;
            const V clamped = ratio < -maxCotangent ? -maxCotangent : (maxCotangent < ratio ? maxCotangent : ratio);
            cot[c] = inverseSine == zero ? (cosine >= zero ? maxCotangent : -maxCotangent) : clamped;
            obtuseAt[c] = cosine < zero;
            // Curvature: the edge opposite corner c, p[c+1] - p[c+2] = -side[c+1], gets w = cot/2
            // (meanCurvatureNormals).
            V* a = sums + kSums * tri[(c + 1) % 3] + kCurvature;
            V* b = sums + kSums * tri[(c + 2) % 3] + kCurvature;
            const V half = 0.5 * cot[c];
            for (int k = 0; k < 3; ++k) {
                const V edge = -side[(c + 1) % 3][k];
                a[k] += half * edge;
                b[k] -= half * edge;
            }
        }
        // The obtuse corner is the last with a negative cosine (there is at most one but for rounding).
        const M anyObtuse = obtuseAt[0] | obtuseAt[1] | obtuseAt[2];
        const M isObtuse[3] = {obtuseAt[0] & ~obtuseAt[1] & ~obtuseAt[2], obtuseAt[1] & ~obtuseAt[2], obtuseAt[2]};
        // Mixed Voronoi area (Meyer et al.): Voronoi region of a non-obtuse triangle, else area halves and quarters.
        // At corner c: |R - P|^2 = |side[c+2]|^2 with cot at Q = p[c+1], |Q - P|^2 = |side[c]|^2 with cot at R.
        const V third = area / 3.0;
        const V halfArea = area / 2.0;
        const V quarter = area / 4.0;
        for (int c = 0; c < 3; ++c) {
            const V voronoi = 0.125 * (length2[(c + 2) % 3] * cot[(c + 1) % 3] + length2[c] * cot[(c + 2) % 3]);
            const V split = isObtuse[c] ? halfArea : quarter;
            const V share = degenerate ? third : (anyObtuse ? split : voronoi);
            sums[kSums * tri[c] + kArea] += share;
        }
    }
}

// One vertex's normal column from its triangle sums and mean ring edge length (see the header's file comment).
template <int L> FACSMAP_LANE_INLINE void normalColumn(const typename Lanes<L>::V* sums, typename Lanes<L>::V meanEdge,
                                                       bool boundary, const OneRingOptions& options,
                                                       typename Lanes<L>::V* out) {
    using V = typename Lanes<L>::V;
    using M = typename Lanes<L>::M;
    const V zero = broadcast<L>(0.0);
    const V* normal = sums + kNormal;
    V direction[3] = {normal[0], normal[1], normal[2]};
    const V length = sqrtLanes<L>(dot3(direction, direction));
    // Reciprocals once, multiplications after: this runs per vertex and AU.
    const M long_ = length > 1e-300;
    const V inverseLength = 1.0 / length;
    for (V& d : direction) d = long_ ? d * inverseLength : d;
    const V area = sums[kArea];
    const M positive = area > zero;
    const V inverseArea = 1.0 / (2.0 * area);
    V h[3];
    for (int k = 0; k < 3; ++k) h[k] = positive ? sums[kCurvature + k] * inverseArea : zero;
    const V hn = sqrtLanes<L>(dot3(h, h));
    if (!boundary) {
        // Mean curvature normal points outward on convex parts and inward on concave ones: align the sign.
        const M curved = hn * meanEdge > options.flatTolerance;
        const V inverse = 1.0 / hn;
        V along = dot3(h, direction) * inverse;
        const V sign = along < zero ? broadcast<L>(-1.0) : broadcast<L>(1.0);
        along *= sign;
        const M take = curved & (along > 0.5);
        for (int k = 0; k < 3; ++k) direction[k] = take ? sign * h[k] * inverse : direction[k];
    }
    for (int k = 0; k < 3; ++k) out[k] = meanEdge * direction[k];
}

// The neutral's part of the fit, shared by every lane.
struct FitBasis {
    const OneRings& rings;
    std::span<const Triangle> triangles;
    const OneRingOptions& options;
    const double* neutral;       // n x 3
    const double* normalColumns; // n x 3
    const Eigen::Matrix3d* inverses;
    const double* eps;
};

// T_i of every vertex for L deformed shapes, positions side by side in `q` (3 vectors per vertex); `fit` bit l of
// vertex i says whether lane l's vertex or 1-ring moved (else its T_i is I). store(i, t) receives T_i column-major.
template <int L, class Store>
FACSMAP_LANE_INLINE void fitTransforms(const FitBasis& basis, const typename Lanes<L>::V* q, typename Lanes<L>::V* sums,
                                       const std::uint8_t* fit, Store&& store) {
    using V = typename Lanes<L>::V;
    using M = typename Lanes<L>::M;
    const std::size_t n = basis.rings.vertexCount();
    std::memset(static_cast<void*>(sums), 0, sizeof(V) * kSums * n);
    accumulateTriangleSums<L>(q, basis.triangles, sums, fit);
    const auto& offsets = basis.rings.offsets();
    const auto& flat = basis.rings.flatNeighbours();
    V identity[9];
    for (int c = 0; c < 9; ++c) identity[c] = broadcast<L>(c % 4 == 0 ? 1.0 : 0.0);
    // Per vertex: cross = V~ V^T accumulated in lanes, then T = (cross + eps I) (V V^T + eps I)^-1.
    for (std::size_t i = 0; i < n; ++i) {
        if (fit[i] == 0) {
            store(i, identity);
            continue;
        }
        V c[9];
        for (V& x : c) x = broadcast<L>(0.0);
        V edgeSum = broadcast<L>(0.0);
        const double* pi = basis.neutral + 3 * i;
        const V* qi = q + 3 * i;
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) {
            const double* pj = basis.neutral + 3 * static_cast<std::size_t>(flat[e]);
            const V* qj = q + 3 * static_cast<std::size_t>(flat[e]);
            const V en[3] = {broadcast<L>(pi[0] - pj[0]), broadcast<L>(pi[1] - pj[1]), broadcast<L>(pi[2] - pj[2])};
            const V d[3] = {qi[0] - qj[0], qi[1] - qj[1], qi[2] - qj[2]};
            edgeSum += sqrtLanes<L>(dot3(d, d));
            for (int col = 0; col < 3; ++col) {
                for (int r = 0; r < 3; ++r) c[3 * col + r] += d[r] * en[col];
            }
        }
        const std::uint32_t ringSize = offsets[i + 1] - offsets[i];
        V dn[3];
        normalColumn<L>(sums + kSums * i, ringSize == 0 ? broadcast<L>(0.0) : edgeSum / static_cast<double>(ringSize),
                        basis.rings.isBoundary(i), basis.options, dn);
        const double* nn = basis.normalColumns + 3 * i;
        for (int col = 0; col < 3; ++col) {
            for (int r = 0; r < 3; ++r) c[3 * col + r] += dn[r] * nn[col];
        }
        for (int k = 0; k < 3; ++k) c[4 * k] += basis.eps[i];
        const Eigen::Matrix3d& inverse = basis.inverses[i];
        const M fitted = maskOf<L>(fit[i]);
        V t[9];
        for (int col = 0; col < 3; ++col) {
            for (int r = 0; r < 3; ++r) {
                const V value = c[r] * inverse(0, col) + c[3 + r] * inverse(1, col) + c[6 + r] * inverse(2, col);
                t[3 * col + r] = fitted ? value : identity[3 * col + r];
            }
        }
        store(i, t);
    }
}

// Lane vectors in a double buffer, aligned to a whole vector (std::vector guarantees only 16 bytes).
template <int L> typename Lanes<L>::V* lanesIn(std::vector<double>& storage, std::size_t vectors) {
    storage.resize(L * (vectors + 1));
    const auto address = reinterpret_cast<std::uintptr_t>(storage.data());
    const std::uintptr_t aligned =
        (address + sizeof(typename Lanes<L>::V) - 1) / sizeof(typename Lanes<L>::V) * sizeof(typename Lanes<L>::V);
    return reinterpret_cast<typename Lanes<L>::V*>(aligned);
}

// Lays `shapes` side by side in q (lanes past shapes.size() get the neutral: still, never fitted) and marks the
// lanes of every vertex to fit: those where the vertex or one of its 1-ring moved (exact comparison).
template <int L> void layOut(const FitBasis& basis, std::span<const Positions* const> shapes, typename Lanes<L>::V* q,
                             std::uint8_t* fit) {
    const std::size_t n = basis.rings.vertexCount();
    std::vector<std::uint8_t> moved(n, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const double* p = basis.neutral + 3 * i;
        for (int r = 0; r < 3; ++r) {
            for (int l = 0; l < L; ++l) {
                const double x = static_cast<std::size_t>(l) < shapes.size() ? shapes[l]->data()[3 * i + r] : p[r];
                q[3 * i + r][l] = x;
                if (x != p[r]) moved[i] |= static_cast<std::uint8_t>(1u << l);
            }
        }
    }
    const auto& offsets = basis.rings.offsets();
    const auto& flat = basis.rings.flatNeighbours();
    for (std::size_t i = 0; i < n; ++i) {
        std::uint8_t bits = moved[i];
        for (std::uint32_t e = offsets[i]; e < offsets[i + 1]; ++e) bits |= moved[flat[e]];
        fit[i] = bits;
    }
}

// Delta = T - I of lanes 0..count-1 into rows of `out` (see fitDeviations).
template <int L> struct DeviationStore {
    float* out;
    std::size_t rowStride;
    std::size_t componentStride;
    std::size_t count;
    FACSMAP_LANE_INLINE void operator()(std::size_t i, const typename Lanes<L>::V* t) const {
        float* row = out + i * rowStride;
        for (int c = 0; c < 9; ++c) {
            const typename Lanes<L>::V delta = t[c] - (c % 4 == 0 ? 1.0 : 0.0);
            for (std::size_t l = 0; l < count; ++l) {
                row[static_cast<std::size_t>(c) * componentStride + l] = static_cast<float>(delta[l]);
            }
        }
    }
};

// The 4-lane fit as one function, so its AVX2 clone holds all of it.
FACSMAP_AVX2_CLONES void fitDeviations4(const FitBasis& basis, const Lanes<4>::V* q, Lanes<4>::V* sums,
                                        const std::uint8_t* fit, const DeviationStore<4>& store) {
    fitTransforms<4>(basis, q, sums, fit, store);
}

// The fit of up to L shapes in `workspace`; store(i, t) receives vertex i's T_i (see fitTransforms). Four lanes
// run in the AVX2 clone (and store Delta through a DeviationStore<4>).
template <int L, class Store> void fitGroup(const FitBasis& basis, std::span<const Positions* const> shapes,
                                            detail::FitWorkspace& workspace, const Store& store) {
    const std::size_t n = basis.rings.vertexCount();
    typename Lanes<L>::V* q = lanesIn<L>(workspace.positions, 3 * n);
    typename Lanes<L>::V* sums = lanesIn<L>(workspace.sums, kSums * n);
    workspace.fit.resize(n);
    layOut<L>(basis, shapes, q, workspace.fit.data());
    if constexpr (L == 4) {
        fitDeviations4(basis, q, sums, workspace.fit.data(), store);
    } else {
        fitTransforms<L>(basis, q, sums, workspace.fit.data(), store);
    }
}

} // namespace

Positions oneRingNormalColumns(const Positions& positions, std::span<const Triangle> triangles, const OneRings& rings,
                               const OneRingOptions& options) {
    checkShape(positions, rings, "oneRingNormalColumns");
    for (const Triangle& tri : triangles) {
        if (tri[0] >= rings.vertexCount() || tri[1] >= rings.vertexCount() || tri[2] >= rings.vertexCount()) {
            throw InvalidInput("oneRingNormalColumns: a triangle index is out of range");
        }
    }
    using V = Lanes<1>::V;
    const auto n = positions.rows();
    std::vector<V> q(3 * static_cast<std::size_t>(n));
    for (std::size_t k = 0; k < q.size(); ++k) q[k][0] = positions.data()[k];
    std::vector<V> sums(kSums * static_cast<std::size_t>(n), broadcast<1>(0.0));
    accumulateTriangleSums<1>(q.data(), triangles, sums.data(), nullptr);
    const auto& offsets = rings.offsets();
    const auto& flat = rings.flatNeighbours();
    Positions columns(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
        const auto vi = static_cast<std::size_t>(i);
        double edgeSum = 0.0;
        for (std::uint32_t e = offsets[vi]; e < offsets[vi + 1]; ++e) {
            edgeSum += (positions.row(i) - positions.row(flat[e])).norm();
        }
        const std::uint32_t ringSize = offsets[vi + 1] - offsets[vi];
        const double edge = ringSize == 0 ? 0.0 : edgeSum / static_cast<double>(ringSize);
        V column[3];
        normalColumn<1>(sums.data() + kSums * vi, broadcast<1>(edge), rings.isBoundary(vi), options, column);
        for (int k = 0; k < 3; ++k) columns(i, k) = column[k][0];
    }
    return columns;
}

Eigen::Matrix3d oneRingTransform(const Eigen::Matrix3Xd& neutral, const Eigen::Matrix3Xd& deformed, double eps) {
    if (neutral.cols() != deformed.cols()) {
        throw InvalidInput("oneRingTransform: 1-ring vectors of different sizes");
    }
    const Eigen::Matrix3d identity = Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d gram = neutral * neutral.transpose() + eps * identity;
    return (deformed * neutral.transpose() + eps * identity) * gram.inverse();
}

OneRingBasis::OneRingBasis(const OneRings& rings, const Positions& neutral, std::span<const Triangle> triangles,
                           const OneRingOptions& options)
    : rings_(rings), triangles_(triangles.begin(), triangles.end()), options_(options), neutral_(neutral) {
    checkShape(neutral, rings, "OneRingBasis");
    normalColumns_ = oneRingNormalColumns(neutral, triangles, rings, options);
    const std::size_t n = rings.vertexCount();
    inverses_.resize(n);
    eps_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const auto row = static_cast<Eigen::Index>(i);
        Eigen::Matrix3d gram = normalColumns_.row(row).transpose() * normalColumns_.row(row);
        for (std::uint32_t j : rings.neighbours(i)) {
            const Eigen::Vector3d e = (neutral.row(row) - neutral.row(j)).transpose();
            gram += e * e.transpose();
        }
        // Relative to the trace so the regularisation is scale free; a tiny floor keeps isolated vertices finite.
        const double eps = std::max(options.regularisation * gram.trace() / 3.0, 1e-300);
        eps_[i] = eps;
        inverses_[i] = (gram + eps * Eigen::Matrix3d::Identity()).inverse();
    }
}

void OneRingBasis::transformsInto(const Positions& deformed, std::span<double> table) const {
    checkShape(deformed, rings_, "OneRingBasis::transforms");
    if (table.size() != 9 * inverses_.size()) {
        throw InvalidInput("OneRingBasis::transformsInto: the table has " + std::to_string(table.size()) +
                           " entries, expected " + std::to_string(9 * inverses_.size()));
    }
    // The lane fit with one lane: the same numbers an AU gets in a group of four.
    const FitBasis basis{rings_,           triangles_, options_, neutral_.data(), normalColumns_.data(),
                         inverses_.data(), eps_.data()};
    detail::FitWorkspace workspace;
    const Positions* shapes[1] = {&deformed};
    fitGroup<1>(basis, shapes, workspace, [&](std::size_t i, const Lanes<1>::V* t) {
        for (int c = 0; c < 9; ++c) table[9 * i + static_cast<std::size_t>(c)] = t[c][0];
    });
}

std::vector<Eigen::Matrix3d> OneRingBasis::transforms(const Positions& deformed) const {
    std::vector<double> table(9 * inverses_.size());
    transformsInto(deformed, table);
    std::vector<Eigen::Matrix3d> result(inverses_.size());
    for (std::size_t i = 0; i < result.size(); ++i) result[i] = Eigen::Map<const Eigen::Matrix3d>(table.data() + 9 * i);
    return result;
}

namespace detail {

void fitDeviations(const OneRingBasis& basis, std::span<const Positions* const> shapes, float* out,
                   std::size_t rowStride, std::size_t componentStride, FitWorkspace& workspace) {
    if (shapes.size() > kFitLanes) {
        throw InvalidInput("fitDeviations: " + std::to_string(shapes.size()) + " shapes, at most " +
                           std::to_string(kFitLanes));
    }
    for (const Positions* shape : shapes) checkShape(*shape, basis.rings_, "OneRingBasis::transforms");
    const FitBasis fitBasis{
        basis.rings_,           basis.triangles_, basis.options_, basis.neutral_.data(), basis.normalColumns_.data(),
        basis.inverses_.data(), basis.eps_.data()};
    // A group of one shape gets one lane, not four of which three would be idle.
    if (shapes.size() == 1) {
        fitGroup<1>(fitBasis, shapes, workspace, DeviationStore<1>{out, rowStride, componentStride, 1});
    } else {
        fitGroup<4>(fitBasis, shapes, workspace, DeviationStore<4>{out, rowStride, componentStride, shapes.size()});
    }
}

} // namespace detail
} // namespace facsmap
