#include "opening_sides.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <queue>
#include <utility>

namespace facsmap::detail {
namespace {

// 0.4 of the span (about 2 cm around an adult mouth, 1.2 cm around an eye): measured on jawOpen with the ICT
// skin as template (tests/solver/transfer_quality_test.cpp's spike score; vertices bound to the other lip than
// most of their target neighbours, template lips labelled from the landmarks' mouth corners): band 0 (no sides)
// Lee Perry-Smith 7.0 (1 spike, 11 such vertices), 0.1: 7.0 (6), 0.25: 0.0 (5), 0.4 and 0.6: 0.0 (5);
// MakeHuman 4.5 for all (16, 16, 14, 10, 10). The synthetic closed mouth of binding_rig_test.cpp needs >= 0.25.
constexpr double kBand = 0.4;

// Per template vertex: its neighbours along border edges (edges of one triangle), in edge order.
std::vector<std::vector<std::uint32_t>> borderNeighbours(const TemplateSurface& surface) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUse;
    for (const Triangle& t : surface.triangles()) {
        for (int e = 0; e < 3; ++e) ++edgeUse[std::minmax(t[e], t[(e + 1) % 3])];
    }
    std::vector<std::vector<std::uint32_t>> border(surface.vertexCount());
    for (const auto& [edge, use] : edgeUse) {
        if (use != 1) continue;
        border[edge.first].push_back(edge.second);
        border[edge.second].push_back(edge.first);
    }
    return border;
}

// The border loop through `start` in breadth-first order; marks its vertices with `loop` in loopOf.
std::vector<std::uint32_t> collectLoop(std::uint32_t start, int loop,
                                       const std::vector<std::vector<std::uint32_t>>& border,
                                       std::vector<int>& loopOf) {
    std::vector<std::uint32_t> vertices{start};
    loopOf[start] = loop;
    for (std::size_t i = 0; i < vertices.size(); ++i) {
        for (std::uint32_t w : border[vertices[i]]) {
            if (loopOf[w] < 0) {
                loopOf[w] = loop;
                vertices.push_back(w);
            }
        }
    }
    return vertices;
}

// A loop's corners: its farthest pair (first found on ties, in loop order: deterministic) and their distance.
struct Corners {
    std::uint32_t first = 0;
    std::uint32_t second = 0;
    double span = 0.0;
};

Corners farthestPair(const TemplateSurface& surface, const std::vector<std::uint32_t>& loop) {
    Corners corners{loop[0], loop[0], 0.0};
    for (std::size_t i = 0; i < loop.size(); ++i) {
        for (std::size_t j = i + 1; j < loop.size(); ++j) {
            const double d = (surface.position(loop[i]) - surface.position(loop[j])).norm();
            if (d > corners.span) {
                corners.span = d;
                corners.first = loop[i];
                corners.second = loop[j];
            }
        }
    }
    return corners;
}

// The two sides: the loop without its corners falls apart into chains, numbered from 0 into `chain`; returns how
// many.
int splitAtCorners(const std::vector<std::uint32_t>& loop, const Corners& corners,
                   const std::vector<std::vector<std::uint32_t>>& border, std::vector<int>& chain) {
    const std::uint32_t c0 = corners.first, c1 = corners.second;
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
    return chains;
}

} // namespace

std::vector<int> openingSides(const TemplateSurface& surface) {
    const std::size_t n = surface.vertexCount();
    const std::vector<std::vector<std::uint32_t>> border = borderNeighbours(surface);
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
        const std::vector<std::uint32_t> loop = collectLoop(start, loops, border, loopOf);
        const Corners corners = farthestPair(surface, loop);
        if (splitAtCorners(loop, corners, border, chain) == 2) {
            for (std::uint32_t v : loop) {
                if (chain[v] < 0) continue;
                side[v] = 2 * loops + chain[v];
                distance[v] = 0.0;
                queue.emplace(0.0, v);
            }
        }
        band.push_back(kBand * corners.span);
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

} // namespace facsmap::detail
