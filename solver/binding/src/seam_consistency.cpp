#include "seam_consistency.hpp"

#include "opening_sides.hpp"

#include "facsmap/core/detail/parallel_for.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>

namespace facsmap::detail {
namespace {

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

// The target's vertex neighbours over its triangles (a quad's diagonal included). core's vertexAdjacency gives
// each vertex's neighbours ascending and without duplicates, as the sorted per-vertex lists it replaces did
// (validate() rules out a face that uses a vertex twice, so no triangle adds a vertex to its own list).
VertexAdjacency triangleAdjacency(const Mesh& target) {
    const std::vector<Triangle> triangles = target.triangles();
    Faces faces;
    faces.reserve(triangles.size(), 3 * triangles.size());
    for (const Triangle& t : triangles) faces.add(std::span<const std::uint32_t>(t));
    return vertexAdjacency(faces, target.vertexCount());
}

// The list in two interleaved halves (even positions, then odd), so both halves of it get their share of the costly
// vertices (near the openings) when the cores split it in two.
std::vector<std::size_t> interleaved(const std::vector<std::size_t>& work) {
    std::vector<std::size_t> out;
    out.reserve(work.size());
    for (std::size_t start = 0; start < 2; ++start) {
        for (std::size_t k = start; k < work.size(); k += 2) out.push_back(work[k]);
    }
    return out;
}

} // namespace

struct SeamConsistency::Scratch {
    explicit Scratch(const TemplateSurface& surface) : ball(surface) {}
    TemplateBall ball;
    std::vector<std::uint32_t> targets;
    std::vector<std::uint32_t> candidates;
};

struct SeamConsistency::Proposal {
    int current = 0; // neighbours agreeing with i's present anchor
    int bestAgree = 0;
    double bestDistance = std::numeric_limits<double>::infinity();
    std::uint32_t bestTriangle = 0;
    Eigen::Vector2d bestBary{0.0, 0.0};
};

SeamConsistency::SeamConsistency(const TemplateSurface& surface, const Mesh& target, Binding& binding)
    : surface_(surface), points_(target.positions), binding_(binding), adjacency_(triangleAdjacency(target)),
      anchor_(target.vertexCount()) {
    for (std::size_t i = 0; i < anchor_.size(); ++i) anchor_[i] = anchorOf(surface_, binding_.points[i]);
    side_ = openingSides(surface_);
}

Eigen::Vector3d SeamConsistency::point(std::size_t i) const {
    return points_.row(static_cast<Eigen::Index>(i)).transpose();
}

// The slack: two of the longest template edges around the anchor, for a coarse template under a fine target
// (neighbouring target vertices may anchor on template vertices an edge or two apart).
double SeamConsistency::slack(std::uint32_t anchor) const {
    double longest = 0.0;
    for (std::uint32_t w : surface_.neighbours(anchor)) {
        longest = std::max(longest, (surface_.position(w) - surface_.position(anchor)).norm());
    }
    return 2.0 * longest;
}

double SeamConsistency::radius(std::size_t i, std::size_t j, std::uint32_t from) const {
    return kStretch * (point(i) - point(j)).norm() + slack(from);
}

// Neighbours of i consistent with i bound near template vertex `a`.
int SeamConsistency::agreement(std::size_t i, std::uint32_t a, Scratch& scratch) const {
    // Most neighbours share the anchor or an adjacent one: no search needed.
    const auto near = surface_.neighbours(a);
    int agree = 0;
    for (std::uint32_t j : adjacent(i)) {
        agree += sidesAgree(side_[a], side_[anchor_[j]]) &&
                         (anchor_[j] == a || std::find(near.begin(), near.end(), anchor_[j]) != near.end())
                     ? 1
                     : 0;
    }
    if (agree == static_cast<int>(adjacent(i).size())) return agree;
    double farthest = 0.0;
    scratch.targets.clear();
    for (std::uint32_t j : adjacent(i)) {
        farthest = std::max(farthest, radius(i, j, a));
        if (sidesAgree(side_[a], side_[anchor_[j]])) scratch.targets.push_back(anchor_[j]);
    }
    scratch.ball.reach(a, farthest, scratch.targets);
    agree = 0;
    for (std::uint32_t j : adjacent(i)) {
        agree += sidesAgree(side_[a], side_[anchor_[j]]) && scratch.ball.contains(anchor_[j]) ? 1 : 0;
    }
    return agree;
}

// The closest point to p on the triangles of the ball's vertices on a's side (the ball grown around a); with
// wholeOnly, only on triangles whose every corner is on a's side.
void SeamConsistency::closestOnSide(const Eigen::Vector3d& p, std::uint32_t a, bool wholeOnly, const Scratch& scratch,
                                    double& best, std::uint32_t& triangle, Eigen::Vector2d& bary) const {
    for (std::uint32_t v : scratch.ball.members()) {
        if (!sidesAgree(side_[a], side_[v])) continue;
        for (std::uint32_t t : surface_.incident(v)) {
            const Triangle& c = surface_.triangles()[t];
            if (!wholeOnly || (sidesAgree(side_[a], side_[c[0]]) && sidesAgree(side_[a], side_[c[1]]) &&
                               sidesAgree(side_[a], side_[c[2]])))
                surface_.consider(p, t, best, triangle, bary);
        }
    }
}

// The closest point to p on the template near template vertex a, on a's side of an opening (near a mouth corner
// the ball reaches round the corner onto the other lip): squared distance, triangle and barycentrics.
void SeamConsistency::closestNear(const Eigen::Vector3d& p, std::uint32_t a, Scratch& scratch, double& best,
                                  std::uint32_t& triangle, Eigen::Vector2d& bary) const {
    scratch.ball.grow(a, kStretch * (p - surface_.position(a)).norm() + slack(a));
    closestOnSide(p, a, false, scratch, best, triangle, bary);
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
    if (!sidesAgree(side_[a], side_[anchorOf(surface_, pointOn(triangle, bary))])) {
        double wholeBest = std::numeric_limits<double>::infinity();
        std::uint32_t wholeTriangle = 0;
        Eigen::Vector2d wholeBary(0, 0);
        closestOnSide(p, a, true, scratch, wholeBest, wholeTriangle, wholeBary);
        if (std::isfinite(wholeBest) && std::sqrt(wholeBest) <= std::sqrt(best) + 0.05 * slack(a)) {
            best = wholeBest;
            triangle = wholeTriangle;
            bary = wholeBary;
        }
    }
}

// What rebinding vertex i could gain, given the present anchors (reads only).
SeamConsistency::Proposal SeamConsistency::propose(std::size_t i, Scratch& scratch) const {
    Proposal r;
    r.current = agreement(i, anchor_[i], scratch);
    r.bestAgree = r.current;
    if (r.current == static_cast<int>(adjacent(i).size())) return r;
    const Eigen::Vector3d p = point(i);
    auto& candidates = scratch.candidates;
    candidates.clear();
    for (std::uint32_t j : adjacent(i)) {
        if (std::find(candidates.begin(), candidates.end(), anchor_[j]) != candidates.end()) continue;
        candidates.push_back(anchor_[j]);
    }
    for (std::uint32_t a : candidates) {
        double best = std::numeric_limits<double>::infinity();
        std::uint32_t triangle = 0;
        Eigen::Vector2d bary(0, 0);
        closestNear(p, a, scratch, best, triangle, bary);
        const int agree = agreement(i, anchorOf(surface_, pointOn(triangle, bary)), scratch);
        if (agree > r.bestAgree || (agree == r.bestAgree && agree > r.current && best < r.bestDistance)) {
            r.bestAgree = agree;
            r.bestDistance = best;
            r.bestTriangle = triangle;
            r.bestBary = bary;
        }
    }
    return r;
}

bool SeamConsistency::eligible(std::size_t i) const { return binding_.points[i].weight > 0.0f && !adjacent(i).empty(); }

void SeamConsistency::rebind(std::size_t i, const Proposal& proposal) {
    const float weight = binding_.points[i].weight;
    binding_.points[i] = surface_.bind(point(i), proposal.bestTriangle, proposal.bestBary, proposal.bestDistance);
    // The fade belongs to the target point's distance from the template, not to the side it follows.
    binding_.points[i].weight = std::max(binding_.points[i].weight, weight);
    anchor_[i] = anchorOf(surface_, binding_.points[i]);
}

void SeamConsistency::run(unsigned threads) {
    const std::size_t n = anchor_.size();
    Scratch own(surface_);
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
        const std::vector<std::size_t> spread = interleaved(work);
        parallelFor(
            spread.size(),
            [&](std::size_t begin, std::size_t end) {
                Scratch scratch(surface_);
                for (std::size_t k = begin; k < end; ++k) proposal[spread[k]] = propose(spread[k], scratch);
            },
            2048, threads);
        std::fill(moved.begin(), moved.end(), 0);
        std::size_t changed = 0;
        for (std::size_t i : work) {
            const Proposal r = moved[i] ? propose(i, own) : proposal[i];
            if (r.current == static_cast<int>(adjacent(i).size()) || r.bestAgree <= r.current) continue;
            rebind(i, r);
            for (std::uint32_t j : adjacent(i)) {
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

} // namespace facsmap::detail
