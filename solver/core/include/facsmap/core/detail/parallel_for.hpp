#pragma once
// Private: the solver's loops over the cores. Results stay deterministic because every index is written by exactly
// one thread and nothing is reduced across threads here. An exception thrown by a body is rethrown on the calling
// thread once every worker has stopped (the first by worker order), instead of terminating the process.

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace facsmap::detail {

// The threads the loops use unless told otherwise: the hardware's, at most 16.
inline std::size_t coreCount() {
    return std::max<std::size_t>(1, std::min<std::size_t>(std::thread::hardware_concurrency(), 16));
}

// Runs work(t) for t in [0, threads) on `threads` threads (t = 0 on the caller's); see the file comment.
template <class Work> void runOnThreads(std::size_t threads, const Work& work) {
    if (threads <= 1) {
        work(std::size_t{0});
        return;
    }
    std::vector<std::exception_ptr> errors(threads);
    std::vector<std::thread> pool;
    pool.reserve(threads - 1);
    auto guarded = [&](std::size_t t) {
        try {
            work(t);
        } catch (...) {
            errors[t] = std::current_exception();
        }
    };
    for (std::size_t t = 1; t < threads; ++t) {
        pool.emplace_back(guarded, t);
    }
    guarded(0);
    for (std::thread& th : pool) {
        th.join();
    }
    for (const std::exception_ptr& error : errors) {
        if (error) {
            std::rethrow_exception(error);
        }
    }
}

// body(begin, end) over one contiguous range of [0, count) per thread; at least `minPerThread` indices a thread,
// at most `threads` threads (0: coreCount()).
template <class Body>
void parallelFor(std::size_t count, const Body& body, std::size_t minPerThread = 2048, std::size_t threads = 0) {
    const std::size_t cap = threads != 0 ? threads : coreCount();
    const std::size_t used = std::min(cap, std::max<std::size_t>(1, count / std::max<std::size_t>(minPerThread, 1)));
    const std::size_t chunk = (count + used - 1) / std::max<std::size_t>(used, 1);
    runOnThreads(used, [&](std::size_t t) {
        const std::size_t begin = std::min(count, t * chunk);
        const std::size_t end = std::min(count, begin + chunk);
        if (begin < end || t == 0) {
            body(begin, end);
        }
    });
}

// body(worker, k) for k in [0, jobs), job k on worker k mod threads (0: coreCount(), at most `jobs`): for a few
// large jobs of similar cost, where `worker` names the caller's per-worker scratch.
template <class Body> void parallelForStrided(std::size_t jobs, std::size_t threads, const Body& body) {
    const std::size_t used = std::min(threads != 0 ? threads : coreCount(), std::max<std::size_t>(jobs, 1));
    runOnThreads(used, [&](std::size_t t) {
        for (std::size_t k = t; k < jobs; k += used) {
            body(static_cast<unsigned>(t), k);
        }
    });
}

// Fixed contiguous chunks, one per thread, at least 4096 items each (the CPU reference of playback); `threads` 0 =
// hardware concurrency. The chunking never changes a value.
template <class Body> void runInChunks(std::size_t count, unsigned threads, const Body& body) {
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    const auto workers = static_cast<unsigned>(
        std::min<std::size_t>(threads != 0 ? threads : hw, std::max<std::size_t>(1, count / 4096)));
    if (workers <= 1) {
        body(std::size_t{0}, count);
        return;
    }
    std::vector<std::thread> pool;
    const std::size_t chunk = (count + workers - 1) / workers;
    for (unsigned w = 1; w < workers; ++w) {
        const std::size_t begin = std::min(count, w * chunk);
        const std::size_t end = std::min(count, begin + chunk);
        pool.emplace_back([&body, begin, end] { body(begin, end); });
    }
    body(std::size_t{0}, std::min(count, chunk));
    for (std::thread& t : pool) {
        t.join();
    }
}

} // namespace facsmap::detail
