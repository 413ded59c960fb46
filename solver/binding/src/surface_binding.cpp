#include "facsmap/binding/surface_binding.hpp"

#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/geometry/surface_query.hpp"

#include "facsmap/geometry/detail/kd_tree.hpp"
#include "facsmap/core/detail/parallel_for.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <map>
#include <queue>
#include <span>
#include <thread>

namespace facsmap {
namespace {

// Closest point of triangle abc to p: barycentrics (b1, b2) of b and c (surface_query's exact test).
Eigen::Vector2d closestBarycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c) {
    Eigen::Vector3d bary;
    (void)closestPointOnTriangle(p, a, b, c, bary);
    return {bary[1], bary[2]};
}

double smoothstep(double edge0, double edge1, double x) {
    if (edge1 <= edge0) return x < edge0 ? 0.0 : 1.0;
    const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// body(begin, end) over contiguous ranges of [0, count) on the requested threads (0: the cores), at least 2048
// points a thread.
template <typename Body> void forChunks(std::size_t count, unsigned threads, const Body& body) {
    detail::parallelFor(count, body, 2048, threads);
}

} // namespace

namespace {

// The triangulated template with what binding a point to it needs: normals, vertex -> incident triangles and
// vertex -> neighbouring vertices (CSR), the border edges, a k-d tree over the vertices.
class TemplateSurface {
  public:
    TemplateSurface(const Mesh& conformedTemplate, const BindingOptions& options)
        : x_(conformedTemplate.positions), tris_(conformedTemplate.triangles()), normals_(vertexNormals(x_, tris_)),
          diagonal_(boundsOf(x_).diagonal()), tree_(x_), options_(options) {
        const auto n = static_cast<std::size_t>(x_.rows());
        start_.assign(n + 1, 0);
        for (const Triangle& t : tris_)
            for (std::uint32_t v : t) ++start_[v + 1];
        for (std::size_t v = 0; v < n; ++v) start_[v + 1] += start_[v];
        incident_.resize(start_.back());
        std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
        for (std::size_t t = 0; t < tris_.size(); ++t)
            for (std::uint32_t v : tris_[t]) incident_[fill[v]++] = static_cast<std::uint32_t>(t);
        std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUse;
        for (const Triangle& t : tris_) {
            for (int e = 0; e < 3; ++e) ++edgeUse[std::minmax(t[e], t[(e + 1) % 3])];
        }
        // borderEdge_[t][k]: the edge opposite corner k of triangle t lies on the border.
        borderEdge_.resize(tris_.size());
        for (std::size_t t = 0; t < tris_.size(); ++t) {
            for (int k = 0; k < 3; ++k) {
                borderEdge_[t][k] = edgeUse[std::minmax(tris_[t][(k + 1) % 3], tris_[t][(k + 2) % 3])] == 1;
            }
        }
        neighbourStart_.assign(n + 1, 0);
        for (const auto& [edge, use] : edgeUse) {
            ++neighbourStart_[edge.first + 1];
            ++neighbourStart_[edge.second + 1];
        }
        for (std::size_t v = 0; v < n; ++v) neighbourStart_[v + 1] += neighbourStart_[v];
        neighbours_.resize(neighbourStart_.back());
        std::vector<std::uint32_t> next(neighbourStart_.begin(), neighbourStart_.end() - 1);
        for (const auto& [edge, use] : edgeUse) {
            neighbours_[next[edge.first]++] = edge.second;
            neighbours_[next[edge.second]++] = edge.first;
        }
    }

    const std::vector<Triangle>& triangles() const noexcept { return tris_; }
    std::size_t vertexCount() const noexcept { return static_cast<std::size_t>(x_.rows()); }
    const detail::KdTree3& tree() const noexcept { return tree_; }
    std::span<const std::uint32_t> incident(std::uint32_t v) const {
        return {incident_.data() + start_[v], start_[v + 1] - start_[v]};
    }
    std::span<const std::uint32_t> neighbours(std::uint32_t v) const {
        return {neighbours_.data() + neighbourStart_[v], neighbourStart_[v + 1] - neighbourStart_[v]};
    }
    Eigen::Vector3d position(std::uint32_t v) const { return x_.row(v).transpose(); }
    double diagonal() const noexcept { return diagonal_; }

    // Tests triangle `t` against the best closest point so far. Ties (a point closest to a shared edge or vertex)
    // go to the lowest triangle index: deterministic.
    void consider(const Eigen::Vector3d& p, std::uint32_t t, double& best, std::uint32_t& bestTriangle,
                  Eigen::Vector2d& bestBary) const {
        const Triangle& tri = tris_[t];
        const Eigen::Vector3d a = x_.row(tri[0]), b = x_.row(tri[1]), c = x_.row(tri[2]);
        const Eigen::Vector2d bary = closestBarycentric(p, a, b, c);
        const double dist = (a + bary[0] * (b - a) + bary[1] * (c - a) - p).squaredNorm();
        if (dist < best || (dist == best && t < bestTriangle)) {
            best = dist;
            bestTriangle = t;
            bestBary = bary;
        }
    }

    // The binding of p to its closest point (squared distance `best`, barycentrics `bary`) on triangle `triangle`.
    BoundPoint bind(const Eigen::Vector3d& p, std::uint32_t triangle, const Eigen::Vector2d& bary, double best) const {
        const Triangle& t = tris_[triangle];
        const Eigen::Vector3d a = x_.row(t[0]), b = x_.row(t[1]), c = x_.row(t[2]);
        const Eigen::Vector3d na = normals_.row(t[0]), nb = normals_.row(t[1]), nc = normals_.row(t[2]);
        const double closest = std::sqrt(best);
        const bool onBorder = (bary[0] + bary[1] >= 1.0 - 1e-9 && borderEdge_[triangle][0]) ||
                              (bary[0] <= 1e-9 && borderEdge_[triangle][1]) ||
                              (bary[1] <= 1e-9 && borderEdge_[triangle][2]);

        // Newton on F(b1, b2, d) = b0 a + b1 b + b2 c + d m(b) - p with m the normalised interpolated normal.
        auto evaluate = [&](const Eigen::Vector3d& u, Eigen::Vector3d& f, Eigen::Matrix3d* jacobian) {
            const Eigen::Vector3d m = (1 - u[0] - u[1]) * na + u[0] * nb + u[1] * nc;
            const double length = m.norm();
            const Eigen::Vector3d mh = m / length;
            f = a + u[0] * (b - a) + u[1] * (c - a) + u[2] * mh - p;
            if (jacobian != nullptr) {
                const Eigen::Matrix3d project = (Eigen::Matrix3d::Identity() - mh * mh.transpose()) / length;
                jacobian->col(0) = (b - a) + u[2] * project * (nb - na);
                jacobian->col(1) = (c - a) + u[2] * project * (nc - na);
                jacobian->col(2) = mh;
            }
            return length > 1e-12;
        };
        Eigen::Vector3d u(bary[0], bary[1], 0.0);
        Eigen::Vector3d f;
        if (evaluate(u, f, nullptr)) {
            const Eigen::Vector3d m = ((1 - u[0] - u[1]) * na + u[0] * nb + u[1] * nc).normalized();
            u[2] = (p - (a + u[0] * (b - a) + u[1] * (c - a))).dot(m);
        }
        Eigen::Vector3d refined = u;
        bool converged = false;
        for (int iteration = 0; iteration < 8; ++iteration) {
            Eigen::Matrix3d jacobian;
            if (!evaluate(refined, f, &jacobian)) break;
            if (f.norm() <= 1e-9 * diagonal_) {
                converged = true;
                break;
            }
            const Eigen::FullPivLU<Eigen::Matrix3d> lu(jacobian);
            if (!lu.isInvertible()) break;
            refined -= lu.solve(f);
        }
        // Only accept a solution that stays on (or just beside) the closest triangle; buildPlaybackRig moves
        // the small excursions onto the triangle for quantisation.
        const bool inside = refined[0] >= -0.05 && refined[1] >= -0.05 && refined[0] + refined[1] <= 1.05;
        if (converged && inside && refined.allFinite()) {
            u = refined;
        }
        BoundPoint bound;
        bound.triangle = triangle;
        bound.b1 = static_cast<float>(u[0]);
        bound.b2 = static_cast<float>(u[1]);
        bound.offset = static_cast<float>(u[2]);
        double weight = 1.0 - smoothstep(options_.fadeStart * diagonal_, options_.fadeEnd * diagonal_, closest);
        if (onBorder && closest > 1e-9 * diagonal_) {
            // How far the point lies beyond the border: its distance from the border within the triangle's plane.
            // (Its full distance would make the weight jump where a point off the surface by some offset passes
            // the border: from 1 just inside to the fade of that offset just outside, a spike at the mouth corners
            // of a closed-lip target.)
            const Eigen::Vector3d cross = (b - a).cross(c - a);
            const Eigen::Vector3d away = p - (a + bary[0] * (b - a) + bary[1] * (c - a));
            double beyond = closest; // a degenerate triangle has no plane
            if (cross.norm() > 0.0) {
                const Eigen::Vector3d normal = cross.normalized();
                beyond = (away - away.dot(normal) * normal).norm();
            }
            weight = std::min(weight, 1.0 - smoothstep(0.0, options_.boundaryFadeEnd * diagonal_, beyond));
        }
        bound.weight = static_cast<float>(weight);
        return bound;
    }

  private:
    const Positions& x_;
    std::vector<Triangle> tris_;
    Positions normals_;
    double diagonal_;
    detail::KdTree3 tree_;
    BindingOptions options_;
    std::vector<std::uint32_t> start_, incident_, neighbourStart_, neighbours_;
    std::vector<std::array<bool, 3>> borderEdge_;
};

// Template vertices within a geodesic radius (Dijkstra along template edges) of a template vertex; reuses its
// buffers between queries.
class TemplateBall {
  public:
    explicit TemplateBall(const TemplateSurface& surface)
        : surface_(surface), distance_(surface.vertexCount(), std::numeric_limits<double>::infinity()) {}

    // Fills members() with the vertices within `radius` of `centre`.
    void grow(std::uint32_t centre, double radius) { search(centre, radius, {}, false); }
    /// As grow, but stops as soon as every vertex of `targets` is within `radius`: contains() then answers
    /// exactly for the targets (a target is reached by a path no longer than `radius` or never), not for others.
    /// The consistency test asks about a vertex's few neighbours, which lie near the centre, so this visits a
    /// fraction of the ball (Lee Perry-Smith: the whole binding 0.63 -> 0.38 s, the same binding).
    void reach(std::uint32_t centre, double radius, std::span<const std::uint32_t> targets) {
        search(centre, radius, targets, true);
    }
    bool contains(std::uint32_t v) const { return !std::isinf(distance_[v]); }
    const std::vector<std::uint32_t>& members() const noexcept { return members_; }

  private:
    // Dijkstra along template edges from `centre` within `radius`; with `untilTargets`, stops once every target
    // has been reached.
    void search(std::uint32_t centre, double radius, std::span<const std::uint32_t> targets, bool untilTargets) {
        for (std::uint32_t v : members_) distance_[v] = std::numeric_limits<double>::infinity();
        members_.clear();
        ++stamp_;
        if (wanted_.size() != distance_.size()) wanted_.assign(distance_.size(), 0);
        std::size_t remaining = 0;
        for (std::uint32_t t : targets) {
            if (wanted_[t] != stamp_) {
                wanted_[t] = stamp_;
                ++remaining;
            }
        }
        auto arrive = [&](std::uint32_t v) {
            members_.push_back(v);
            if (wanted_[v] == stamp_) --remaining;
        };
        using Entry = std::pair<double, std::uint32_t>;
        std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
        distance_[centre] = 0.0;
        arrive(centre);
        queue.emplace(0.0, centre);
        while (!queue.empty() && (!untilTargets || remaining > 0)) {
            const auto [d, v] = queue.top();
            queue.pop();
            if (d > distance_[v]) continue;
            const Eigen::Vector3d pv = surface_.position(v);
            for (std::uint32_t w : surface_.neighbours(v)) {
                const double dw = d + (surface_.position(w) - pv).norm();
                if (dw > radius || dw >= distance_[w]) continue;
                if (std::isinf(distance_[w])) arrive(w);
                distance_[w] = dw;
                queue.emplace(dw, w);
            }
        }
    }

    const TemplateSurface& surface_;
    std::vector<double> distance_;
    std::vector<std::uint32_t> members_;
    std::vector<std::uint64_t> wanted_; // == stamp_: a target of the current search
    std::uint64_t stamp_ = 0;
};

// The side of a template opening each template vertex near it lies on: -1 for none, else 2 * opening + side.
// An opening that a target can close (lips, eyelids) is a slit between two corners; its border loop is split at
// the two loop vertices farthest apart (the mouth or eye corners) into its two sides (upper and lower lip), and every
// vertex within `kBand` of the loop's corner-to-corner span, along the template surface, takes the side of the
// nearest loop vertex. Near the corners the two lips are close along the surface, so the surface distance alone does
// not tell them apart; the side does. Loops that are no slit (a neck cut) get sides too; there they only split one
// continuous surface along a line, and a target vertex across that line finds no closer point on the other side,
// so its binding stays as it is.
std::vector<int> openingSides(const TemplateSurface& surface) {
    // 0.4 of the span (about 2 cm around an adult mouth, 1.2 cm around an eye): measured on jawOpen with the ICT
    // skin as template (tests/solver/transfer_quality_test.cpp's spike score; vertices bound to the other lip than
    // most of their target neighbours, template lips labelled from the landmarks' mouth corners): band 0 (no sides)
    // Lee Perry-Smith 7.0 (1 spike, 11 such vertices), 0.1: 7.0 (6), 0.25: 0.0 (5), 0.4 and 0.6: 0.0 (5);
    // MakeHuman 4.5 for all (16, 16, 14, 10, 10). The synthetic closed mouth of binding_rig_test.cpp needs >= 0.25.
    constexpr double kBand = 0.4;
    const std::size_t n = surface.vertexCount();
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUse;
    for (const Triangle& t : surface.triangles()) {
        for (int e = 0; e < 3; ++e) ++edgeUse[std::minmax(t[e], t[(e + 1) % 3])];
    }
    std::vector<std::vector<std::uint32_t>> border(n);
    for (const auto& [edge, use] : edgeUse) {
        if (use != 1) continue;
        border[edge.first].push_back(edge.second);
        border[edge.second].push_back(edge.first);
    }
    std::vector<int> side(n, -1);
    std::vector<double> distance(n, std::numeric_limits<double>::infinity());
    using Entry = std::pair<double, std::uint32_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
    std::vector<double> band; // per opening
    std::vector<int> loopOf(n, -1);
    std::vector<int> chain(n, -1); // per loop vertex: its chain within its loop (loops are disjoint)
    int loops = 0;
    for (std::uint32_t start = 0; start < n; ++start) {
        if (border[start].empty() || loopOf[start] >= 0) continue;
        std::vector<std::uint32_t> loop{start};
        loopOf[start] = loops;
        for (std::size_t i = 0; i < loop.size(); ++i) {
            for (std::uint32_t w : border[loop[i]]) {
                if (loopOf[w] < 0) {
                    loopOf[w] = loops;
                    loop.push_back(w);
                }
            }
        }
        // The corners: the farthest pair (first found on ties, in loop order: deterministic).
        std::uint32_t c0 = loop[0], c1 = loop[0];
        double span = 0.0;
        for (std::size_t i = 0; i < loop.size(); ++i) {
            for (std::size_t j = i + 1; j < loop.size(); ++j) {
                const double d = (surface.position(loop[i]) - surface.position(loop[j])).norm();
                if (d > span) {
                    span = d;
                    c0 = loop[i];
                    c1 = loop[j];
                }
            }
        }
        // The two sides: the loop without its corners falls apart into two chains.
        int chains = 0;
        for (std::uint32_t v : loop) {
            if (v == c0 || v == c1 || chain[v] >= 0) continue;
            std::vector<std::uint32_t> stack{v};
            chain[v] = chains;
            while (!stack.empty()) {
                const std::uint32_t a = stack.back();
                stack.pop_back();
                for (std::uint32_t w : border[a]) {
                    if (w != c0 && w != c1 && chain[w] < 0) {
                        chain[w] = chains;
                        stack.push_back(w);
                    }
                }
            }
            ++chains;
        }
        if (chains == 2) {
            for (std::uint32_t v : loop) {
                if (chain[v] < 0) continue;
                side[v] = 2 * loops + chain[v];
                distance[v] = 0.0;
                queue.emplace(0.0, v);
            }
        }
        band.push_back(kBand * span);
        ++loops;
    }
    // Nearest loop vertex along the template edges, within the band of its opening.
    while (!queue.empty()) {
        const auto [d, v] = queue.top();
        queue.pop();
        if (d > distance[v]) continue;
        const double limit = band[static_cast<std::size_t>(side[v] / 2)];
        for (std::uint32_t w : surface.neighbours(v)) {
            const double dw = d + (surface.position(w) - surface.position(v)).norm();
            if (dw > limit || dw >= distance[w]) continue;
            distance[w] = dw;
            side[w] = side[v];
            queue.emplace(dw, w);
        }
    }
    return side;
}

// Whether anchors with these opening sides may belong to neighbouring target points: not on the two sides of one
// opening.
bool sidesAgree(int a, int b) { return a < 0 || b < 0 || a / 2 != b / 2 || a == b; }

// A point on `triangle` at barycentrics (b1, b2), as far as anchorOf needs it (no offset, no weight).
BoundPoint pointOn(std::uint32_t triangle, const Eigen::Vector2d& bary) {
    BoundPoint b;
    b.triangle = triangle;
    b.b1 = static_cast<float>(bary[0]);
    b.b2 = static_cast<float>(bary[1]);
    return b;
}

// The template vertex a bound point follows most: the corner with the largest barycentric weight.
std::uint32_t anchorOf(const TemplateSurface& surface, const BoundPoint& b) {
    const Triangle& t = surface.triangles()[b.triangle];
    const float b0 = 1.0f - b.b1 - b.b2;
    if (b0 >= b.b1 && b0 >= b.b2) return t[0];
    return b.b1 >= b.b2 ? t[1] : t[2];
}

Binding bindPoints(const TemplateSurface& surface, const Positions& densePoints, const BindingOptions& options) {
    Binding binding;
    binding.templateTriangles = surface.triangles();
    const std::size_t k =
        std::min<std::size_t>(std::max<std::size_t>(options.nearestVertices, 1), surface.vertexCount());
    binding.points.resize(static_cast<std::size_t>(densePoints.rows()));
    forChunks(binding.points.size(), options.threads, [&](std::size_t begin, std::size_t end) {
        std::vector<std::uint32_t> nearest(k);
        std::vector<double> distances(k);
        // Which point last considered each triangle: the k nearest vertices share most of their incident triangles
        // (8 vertices, ~48 incidences, ~20 triangles), and each is tested once. The winner does not change: ties go
        // to the lowest triangle index whatever the order.
        std::vector<std::size_t> consideredFor(surface.triangles().size(), std::numeric_limits<std::size_t>::max());
        for (std::size_t i = begin; i < end; ++i) {
            const Eigen::Vector3d p = densePoints.row(static_cast<Eigen::Index>(i)).transpose();
            const std::size_t found = surface.tree().knn(p, k, nearest.data(), distances.data());
            double best = std::numeric_limits<double>::infinity();
            std::uint32_t bestTriangle = 0;
            Eigen::Vector2d bestBary(0, 0);
            for (std::size_t q = 0; q < found; ++q) {
                for (std::uint32_t t : surface.incident(nearest[q])) {
                    if (consideredFor[t] == i) continue;
                    consideredFor[t] = i;
                    surface.consider(p, t, best, bestTriangle, bestBary);
                }
            }
            binding.points[i] = surface.bind(p, bestTriangle, bestBary, best);
        }
    });
    return binding;
}

// Where the conformed template has an opening that the target has closed (lips or eyelids resting on each other in
// the scan), both sides of the template opening lie on the target's seam, and the closest point alone binds seam
// vertices to one side or the other at random: when the opening moves apart, single vertices of one lip follow the
// other and the seam tears into spikes. The target's own mesh says which vertices belong together: two target
// neighbours are consistent when their anchors are close along the template surface too (an opening makes the
// template path between the lips go round the mouth corner) and not on the two sides of one opening (near a corner
// the way round is short; openingSides). A vertex that agrees with fewer of its neighbours than it could is rebound
// to the closest point near a neighbour's anchor, on that anchor's side, that agrees with most neighbours; repeated in
// vertex order (deterministic) until nothing changes. A target without an opening the template has keeps its
// closest-point binding: there every vertex agrees with its neighbours.
void makeNeighbourhoodConsistent(const TemplateSurface& surface, const Mesh& target, Binding& binding,
                                 unsigned threads) {
    // Two target neighbours agree when their anchors are within kStretch times their distance plus `slack` along
    // the template surface: the template path may be longer than the target edge (the template is coarser and
    // bends), but not as long as the way round a mouth corner. Chosen by judgement; measured afterwards (jawOpen
    // spike score, Lee Perry-Smith / MakeHuman, with the sides of openings): kStretch 2, 3, 4, 6 with slack 1, 2, 3
    // edges all give 0.0 / 4.5, and > 4x stretched target edges near the mouth 254..270 / 100 (the seam's own edges
    // must stretch when the mouth opens); smaller radii rebind more vertices (24 against 9 at 2 and 1), so the
    // chosen middle stays.
    constexpr double kStretch = 3.0;
    // At most 8 passes: a wrong vertex is rebound once most of its neighbours are right, so a run of wrong seam
    // vertices is repaired from its ends inwards; measured: nothing changes after pass 2 (Lee Perry-Smith: 31, 5,
    // 0 vertices rebound; MakeHuman: 6, 0; the synthetic mouth: 12, 1, 0), so 8 is a bound, not a tuned figure.
    constexpr int kPasses = 8;
    const auto n = target.vertexCount();
    std::vector<std::vector<std::uint32_t>> adjacent(n);
    for (const Triangle& t : target.triangles()) {
        for (int e = 0; e < 3; ++e) {
            adjacent[t[e]].push_back(t[(e + 1) % 3]);
            adjacent[t[(e + 1) % 3]].push_back(t[e]);
        }
    }
    for (auto& list : adjacent) {
        std::sort(list.begin(), list.end());
        list.erase(std::unique(list.begin(), list.end()), list.end());
    }
    // The slack: two of the longest template edges around the anchor, for a coarse template under a fine target
    // (neighbouring target vertices may anchor on template vertices an edge or two apart).
    auto slack = [&](std::uint32_t anchor) {
        double longest = 0.0;
        for (std::uint32_t w : surface.neighbours(anchor)) {
            longest = std::max(longest, (surface.position(w) - surface.position(anchor)).norm());
        }
        return 2.0 * longest;
    };
    std::vector<std::uint32_t> anchor(n);
    for (std::size_t i = 0; i < n; ++i) anchor[i] = anchorOf(surface, binding.points[i]);
    const std::vector<int> side = openingSides(surface);
    auto point = [&](std::size_t i) -> Eigen::Vector3d {
        return target.positions.row(static_cast<Eigen::Index>(i)).transpose();
    };
    auto radius = [&](std::size_t i, std::size_t j, std::uint32_t from) {
        return kStretch * (point(i) - point(j)).norm() + slack(from);
    };
    // Per thread: the ball and the targets list are scratch.
    struct Scratch {
        explicit Scratch(const TemplateSurface& surface) : ball(surface) {}
        TemplateBall ball;
        std::vector<std::uint32_t> targets;
        std::vector<std::uint32_t> candidates;
    };
    // Neighbours of i consistent with i bound near template vertex `a`.
    auto agreement = [&](std::size_t i, std::uint32_t a, Scratch& scratch) {
        // Most neighbours share the anchor or an adjacent one: no search needed.
        const auto near = surface.neighbours(a);
        int agree = 0;
        for (std::uint32_t j : adjacent[i]) {
            agree += sidesAgree(side[a], side[anchor[j]]) &&
                             (anchor[j] == a || std::find(near.begin(), near.end(), anchor[j]) != near.end())
                         ? 1
                         : 0;
        }
        if (agree == static_cast<int>(adjacent[i].size())) return agree;
        double farthest = 0.0;
        scratch.targets.clear();
        for (std::uint32_t j : adjacent[i]) {
            farthest = std::max(farthest, radius(i, j, a));
            if (sidesAgree(side[a], side[anchor[j]])) scratch.targets.push_back(anchor[j]);
        }
        scratch.ball.reach(a, farthest, scratch.targets);
        agree = 0;
        for (std::uint32_t j : adjacent[i]) {
            agree += sidesAgree(side[a], side[anchor[j]]) && scratch.ball.contains(anchor[j]) ? 1 : 0;
        }
        return agree;
    };
    // The closest point to p on the triangles of the ball's vertices on a's side (the ball grown around a); with
    // wholeOnly, only on triangles whose every corner is on a's side.
    auto closestOnSide = [&](const Eigen::Vector3d& p, std::uint32_t a, bool wholeOnly, const Scratch& scratch,
                             double& best, std::uint32_t& triangle, Eigen::Vector2d& bary) {
        for (std::uint32_t v : scratch.ball.members()) {
            if (!sidesAgree(side[a], side[v])) continue;
            for (std::uint32_t t : surface.incident(v)) {
                const Triangle& c = surface.triangles()[t];
                if (!wholeOnly || (sidesAgree(side[a], side[c[0]]) && sidesAgree(side[a], side[c[1]]) &&
                                   sidesAgree(side[a], side[c[2]])))
                    surface.consider(p, t, best, triangle, bary);
            }
        }
    };
    // What rebinding vertex i could gain, given the present anchors (reads only).
    struct Proposal {
        int current = 0; // neighbours agreeing with i's present anchor
        int bestAgree = 0;
        double bestDistance = std::numeric_limits<double>::infinity();
        std::uint32_t bestTriangle = 0;
        Eigen::Vector2d bestBary{0.0, 0.0};
    };
    auto propose = [&](std::size_t i, Scratch& scratch) {
        Proposal r;
        r.current = agreement(i, anchor[i], scratch);
        r.bestAgree = r.current;
        if (r.current == static_cast<int>(adjacent[i].size())) return r;
        const Eigen::Vector3d p = point(i);
        auto& candidates = scratch.candidates;
        candidates.clear();
        for (std::uint32_t j : adjacent[i]) {
            if (std::find(candidates.begin(), candidates.end(), anchor[j]) != candidates.end()) continue;
            candidates.push_back(anchor[j]);
        }
        for (std::uint32_t a : candidates) {
            // The closest point on the template near this neighbour's anchor, on its side of an opening (near
            // a mouth corner the ball reaches round the corner onto the other lip).
            scratch.ball.grow(a, kStretch * (p - surface.position(a)).norm() + slack(a));
            double best = std::numeric_limits<double>::infinity();
            std::uint32_t triangle = 0;
            Eigen::Vector2d bary(0, 0);
            closestOnSide(p, a, false, scratch, best, triangle, bary);
            BoundPoint trial = pointOn(triangle, bary);
            // Near a corner, a triangle of a vertex on a's side can have its other corners on the other side, and
            // the closest point on it then anchors there again. Where a triangle wholly on a's side is about as
            // close (within a tenth of a template edge: the point lies where the two sides meet, a closed seam), it
            // is taken instead. Measured, jawOpen spike score on Lee Perry-Smith: 0.0 as before with the default
            // fit; with one factorisation per stage (refactorShare 1) 17.0 -> 2.1 (0.0 within a fifth of an edge,
            // but that moved a point of the synthetic closed mouth, 0.35 from its slit, 0.035 off its projection);
            // with landmark floor 8 21.0 -> 14.5 (a seam vertex whose six neighbours followed the upper lip found
            // only such a triangle and stayed on the lower lip). Taken at any distance, the MediaPipe mask's open
            // eyes lost their blink (lid gap 0.23 against at most 0.14): its eye-corner points lie on the
            // straddling triangles themselves.
            if (!sidesAgree(side[a], side[anchorOf(surface, trial)])) {
                double wholeBest = std::numeric_limits<double>::infinity();
                std::uint32_t wholeTriangle = 0;
                Eigen::Vector2d wholeBary(0, 0);
                closestOnSide(p, a, true, scratch, wholeBest, wholeTriangle, wholeBary);
                if (std::isfinite(wholeBest) && std::sqrt(wholeBest) <= std::sqrt(best) + 0.05 * slack(a)) {
                    best = wholeBest;
                    triangle = wholeTriangle;
                    bary = wholeBary;
                    trial = pointOn(triangle, bary);
                }
            }
            const int agree = agreement(i, anchorOf(surface, trial), scratch);
            if (agree > r.bestAgree || (agree == r.bestAgree && agree > r.current && best < r.bestDistance)) {
                r.bestAgree = agree;
                r.bestDistance = best;
                r.bestTriangle = triangle;
                r.bestBary = bary;
            }
        }
        return r;
    };
    auto eligible = [&](std::size_t i) { return binding.points[i].weight > 0.0f && !adjacent[i].empty(); };
    Scratch own(surface);
    std::vector<Proposal> proposal(n);
    std::vector<std::size_t> work;
    // After the first pass only vertices next to a rebound one can change.
    std::vector<char> dirty(n, 1), nextDirty(n, 0), moved(n, 0);
    for (int pass = 0; pass < kPasses; ++pass) {
        // The passes rebind in vertex order, each vertex seeing the rebinds before it (deterministic). A vertex's
        // proposal depends only on its neighbours' anchors, so every proposal is first made on the cores from the
        // anchors at the pass's start and used as is where no neighbour was rebound before the vertex's turn:
        // the same result as one thread (Lee Perry-Smith: 542 of 7,895 vertices search for a better binding).
        work.clear();
        for (std::size_t i = 0; i < n; ++i) {
            if (dirty[i] && eligible(i)) work.push_back(i);
        }
        // Interleaved, so both halves of the list get their share of the costly vertices (near the openings).
        std::vector<std::size_t> interleaved;
        interleaved.reserve(work.size());
        for (std::size_t start = 0; start < 2; ++start) {
            for (std::size_t k = start; k < work.size(); k += 2) interleaved.push_back(work[k]);
        }
        forChunks(interleaved.size(), threads, [&](std::size_t begin, std::size_t end) {
            Scratch scratch(surface);
            for (std::size_t k = begin; k < end; ++k) proposal[interleaved[k]] = propose(interleaved[k], scratch);
        });
        std::fill(moved.begin(), moved.end(), 0);
        std::size_t changed = 0;
        for (std::size_t i : work) {
            const Proposal r = moved[i] ? propose(i, own) : proposal[i];
            if (r.current == static_cast<int>(adjacent[i].size()) || r.bestAgree <= r.current) continue;
            const float weight = binding.points[i].weight;
            binding.points[i] = surface.bind(point(i), r.bestTriangle, r.bestBary, r.bestDistance);
            // The fade belongs to the target point's distance from the template, not to the side it follows.
            binding.points[i].weight = std::max(binding.points[i].weight, weight);
            anchor[i] = anchorOf(surface, binding.points[i]);
            for (std::uint32_t j : adjacent[i]) {
                nextDirty[j] = 1;
                moved[j] = 1; // its proposal, if still to come in this pass, is stale
            }
            ++changed;
        }
        if (changed == 0) break;
        dirty.swap(nextDirty);
        std::fill(nextDirty.begin(), nextDirty.end(), 0);
    }
}

void checkInputs(const Mesh& conformedTemplate, const Positions& densePoints) {
    if (conformedTemplate.faces.empty()) {
        throw InvalidInput("bindToSurface: the template has no faces");
    }
    conformedTemplate.validate("bindToSurface: template");
    if (!densePoints.allFinite()) {
        throw InvalidInput("bindToSurface: dense points contain a non-finite coordinate");
    }
}

} // namespace

Binding bindToSurface(const Mesh& conformedTemplate, const Positions& densePoints, const BindingOptions& options) {
    checkInputs(conformedTemplate, densePoints);
    const TemplateSurface surface(conformedTemplate, options);
    return bindPoints(surface, densePoints, options);
}

Binding bindToSurface(const Mesh& conformedTemplate, const Mesh& target, const BindingOptions& options) {
    checkInputs(conformedTemplate, target.positions);
    target.validate("bindToSurface: target");
    const TemplateSurface surface(conformedTemplate, options);
    Binding binding = bindPoints(surface, target.positions, options);
    if (!target.faces.empty()) makeNeighbourhoodConsistent(surface, target, binding, options.threads);
    return binding;
}

void applyBinding(const Binding& binding, const Positions& targetRest, const Positions& targetRestNormals,
                  const Positions& restTemplate, const Positions& restTemplateNormals,
                  const Positions& deformedTemplate, const Positions& deformedTemplateNormals, Positions& positions,
                  Positions& normals, unsigned threads) {
    const auto count = static_cast<Eigen::Index>(binding.points.size());
    if (targetRest.rows() != count || (targetRestNormals.rows() != 0 && targetRestNormals.rows() != count)) {
        throw InvalidInput("applyBinding: target rest positions/normals do not match the binding's " +
                           std::to_string(count) + " points");
    }
    const Eigen::Index templateSize = restTemplate.rows();
    if (restTemplateNormals.rows() != templateSize || deformedTemplate.rows() != templateSize ||
        deformedTemplateNormals.rows() != templateSize) {
        throw InvalidInput("applyBinding: template positions/normals differ in size");
    }
    for (const Triangle& t : binding.templateTriangles) {
        for (std::uint32_t v : t) {
            if (v >= templateSize)
                throw InvalidInput("applyBinding: binding triangle uses a vertex beyond the template");
        }
    }
    for (const BoundPoint& b : binding.points) {
        if (b.triangle >= binding.templateTriangles.size())
            throw InvalidInput("applyBinding: triangle index out of range");
    }
    positions.resize(count, 3);
    normals.resize(count, 3);
    using V3 = Eigen::Vector3f;
    auto row = [](const Positions& m, std::uint32_t i) -> V3 { return m.row(i).transpose().cast<float>(); };
    forChunks(binding.points.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            const BoundPoint& b = binding.points[i];
            const Triangle& t = binding.templateTriangles[b.triangle];
            const float b0 = 1.0f - b.b1 - b.b2;
            auto surface = [&](const Positions& xs, const Positions& ns, V3& q, V3& m) {
                const V3 interpolated = b0 * row(ns, t[0]) + b.b1 * row(ns, t[1]) + b.b2 * row(ns, t[2]);
                const float length = interpolated.norm();
                m = length > 0.0f ? V3(interpolated / length) : V3::Zero();
                q = b0 * row(xs, t[0]) + b.b1 * row(xs, t[1]) + b.b2 * row(xs, t[2]) + b.offset * m;
            };
            V3 q0, m0, q1, m1;
            surface(restTemplate, restTemplateNormals, q0, m0);
            surface(deformedTemplate, deformedTemplateNormals, q1, m1);
            const auto r = static_cast<Eigen::Index>(i);
            const V3 rest = targetRest.row(r).transpose().cast<float>();
            positions.row(r) = (rest + b.weight * (q1 - q0)).cast<double>().transpose();
            const V3 restNormal =
                targetRestNormals.rows() != 0 ? V3(targetRestNormals.row(r).transpose().cast<float>()) : m0;
            V3 normal = restNormal + b.weight * (m1 - m0);
            const float length = normal.norm();
            normal = length > 0.0f ? V3(normal / length) : restNormal;
            normals.row(r) = normal.cast<double>().transpose();
        }
    });
}

} // namespace facsmap
