// The solver's private loops over the cores (solver/core/include/facsmap/core/detail/parallel_for.hpp): every index once, the requested thread
// count honoured, and an exception of a worker rethrown on the caller instead of terminating the process.

#include "facsmap/core/detail/parallel_for.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

namespace facsmap {
namespace {

TEST(ParallelFor, EveryIndexOnceInContiguousRanges) {
    for (std::size_t count : {0UL, 1UL, 5UL, 4095UL, 10000UL}) {
        std::vector<std::atomic<int>> seen(count);
        std::atomic<int> calls{0};
        detail::parallelFor(
            count,
            [&](std::size_t begin, std::size_t end) {
                ++calls;
                for (std::size_t i = begin; i < end; ++i) ++seen[i];
            },
            1000, 4);
        for (std::size_t i = 0; i < count; ++i) EXPECT_EQ(seen[i].load(), 1) << "count " << count << " index " << i;
        EXPECT_LE(calls.load(), 4);
        EXPECT_GE(calls.load(), 1); // a single range is still visited, even when empty
    }
}

TEST(ParallelFor, StridedJobsOnTheirWorker) {
    std::vector<unsigned> worker(35, 99);
    detail::parallelForStrided(worker.size(), 3, [&](unsigned w, std::size_t k) { worker[k] = w; });
    for (std::size_t k = 0; k < worker.size(); ++k) EXPECT_EQ(worker[k], k % 3);
    // Fewer jobs than threads: one worker a job.
    std::vector<unsigned> few(2, 99);
    detail::parallelForStrided(few.size(), 8, [&](unsigned w, std::size_t k) { few[k] = w; });
    EXPECT_EQ(few[0], 0u);
    EXPECT_EQ(few[1], 1u);
}

TEST(ParallelFor, AWorkersExceptionReachesTheCaller) {
    // Thrown on a worker thread (not the caller's range 0): without the rethrow this would call std::terminate.
    EXPECT_THROW(detail::parallelFor(
                     8000,
                     [](std::size_t begin, std::size_t) {
                         if (begin > 0) throw std::runtime_error("worker");
                     },
                     1000, 4),
                 std::runtime_error);
    EXPECT_THROW(detail::parallelForStrided(10, 2,
                                            [](unsigned w, std::size_t) {
                                                if (w == 1) throw std::invalid_argument("worker 1");
                                            }),
                 std::invalid_argument);
    // Every worker finished before the rethrow: all other indices were still visited.
    std::vector<std::atomic<int>> seen(8000);
    try {
        detail::parallelFor(
            seen.size(),
            [&](std::size_t begin, std::size_t end) {
                for (std::size_t i = begin; i < end; ++i) ++seen[i];
                if (begin == 0) throw std::runtime_error("caller's range");
            },
            1000, 4);
        FAIL() << "no exception";
    } catch (const std::runtime_error&) {
    }
    for (const auto& s : seen) EXPECT_EQ(s.load(), 1);
}

} // namespace
} // namespace facsmap
