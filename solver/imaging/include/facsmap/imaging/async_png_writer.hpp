#pragma once
/// @file
/// AsyncPngWriter: PNG encoding (zlib) and file writing on worker threads behind a bounded queue, so a render loop
/// hands a frame over and goes on drawing. The bound caps memory (capacity images at most wait); when it is full
/// write() blocks until a worker takes one, which is the back-pressure a renderer faster than zlib needs.
/// Each file is written atomically (image_io.hpp), so a failed or abandoned write never leaves a partial file.
/// The first error of any worker is kept, later queued images are dropped, and the error is rethrown by the next
/// write() or by finish().

#include "facsmap/imaging/image_io.hpp"

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <thread>
#include <vector>

namespace facsmap {

class AsyncPngWriter {
  public:
    /// Starts `workers` threads (1..16) with room for `capacity` (>= 1) queued images.
    /// @throws InvalidInput on a worker count or capacity out of range.
    explicit AsyncPngWriter(std::size_t capacity = 4, std::size_t workers = 1);
    /// Writes what is still queued (errors are swallowed here: call finish() to see them) and joins the workers.
    ~AsyncPngWriter();
    AsyncPngWriter(const AsyncPngWriter&) = delete;
    AsyncPngWriter& operator=(const AsyncPngWriter&) = delete;

    /// Queues `image` to be written to `file`; blocks while the queue is full.
    /// @throws the first error (IoError, InvalidInput) of an earlier write; InvalidInput after finish().
    void write(std::filesystem::path file, Image image);
    /// Waits until every queued image is written, then stops the workers. Calling it again is a no-op returning
    /// the same outcome.
    /// @throws the first error of any write.
    void finish();

    /// Files written so far.
    std::size_t written() const;

  private:
    struct Job {
        std::filesystem::path file;
        Image image;
    };
    void run();
    void rethrowLocked(std::unique_lock<std::mutex>& lock);

    std::size_t capacity_;
    mutable std::mutex mutex_;
    std::condition_variable notEmpty_;
    std::condition_variable notFull_;
    std::deque<Job> queue_;
    std::size_t written_ = 0;
    bool stopping_ = false;
    std::exception_ptr error_;
    std::vector<std::thread> workers_;
};

} // namespace facsmap
