#pragma once
// Private: splits [0, count) into one contiguous range per core. Results stay deterministic because every
// index is written by exactly one thread and nothing is reduced across threads here.

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace facsmap::detail {

// The threads parallelFor uses: the hardware's, at most 16.
inline std::size_t coreCount() {
    return std::max<std::size_t>(1, std::min<std::size_t>(std::thread::hardware_concurrency(), 16));
}

template <class Body> void parallelFor(std::size_t count, const Body& body, std::size_t minPerThread = 2048) {
    const std::size_t cores = coreCount();
    const std::size_t threads = std::min(cores, std::max<std::size_t>(1, count / minPerThread));
    if (threads <= 1) {
        body(std::size_t{0}, count);
        return;
    }
    std::vector<std::thread> pool;
    const std::size_t chunk = (count + threads - 1) / threads;
    for (std::size_t t = 1; t < threads; ++t) {
        const std::size_t begin = t * chunk;
        const std::size_t end = std::min(count, begin + chunk);
        if (begin < end) {
            pool.emplace_back([&body, begin, end] { body(begin, end); });
        }
    }
    body(std::size_t{0}, std::min(count, chunk));
    for (std::thread& th : pool) {
        th.join();
    }
}

} // namespace facsmap::detail
