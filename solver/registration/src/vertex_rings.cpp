#include "vertex_rings.hpp"

#include <cstdint>
#include <queue>

namespace facsmap {

std::vector<bool> withinRings(const std::vector<bool>& seed, const VertexAdjacency& adjacency, int rings) {
    const std::size_t n = seed.size();
    std::vector<int> depth(n, -1); // breadth-first: the edge distance to the seed, -1 beyond `rings`
    std::queue<std::uint32_t> queue;
    for (std::size_t i = 0; i < n; ++i) {
        if (seed[i]) {
            depth[i] = 0;
            queue.push(static_cast<std::uint32_t>(i));
        }
    }
    while (!queue.empty()) {
        const std::uint32_t v = queue.front();
        queue.pop();
        if (depth[v] >= rings) {
            continue;
        }
        for (const std::uint32_t w : adjacency.of(v)) {
            if (depth[w] < 0) {
                depth[w] = depth[v] + 1;
                queue.push(w);
            }
        }
    }
    std::vector<bool> near(n);
    for (std::size_t i = 0; i < n; ++i) {
        near[i] = depth[i] >= 0;
    }
    return near;
}

} // namespace facsmap
