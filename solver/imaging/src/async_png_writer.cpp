#include "facsmap/imaging/async_png_writer.hpp"

#include "facsmap/core/error.hpp"

#include <string>

namespace facsmap {

AsyncPngWriter::AsyncPngWriter(std::size_t capacity, std::size_t workers) : capacity_(capacity) {
    if (capacity == 0 || capacity > 1024) {
        throw InvalidInput("AsyncPngWriter: queue capacity " + std::to_string(capacity) + " outside 1..1024");
    }
    if (workers == 0 || workers > 16) {
        throw InvalidInput("AsyncPngWriter: " + std::to_string(workers) + " workers outside 1..16");
    }
    workers_.reserve(workers);
    for (std::size_t k = 0; k < workers; ++k) {
        workers_.emplace_back([this] { run(); });
    }
}

AsyncPngWriter::~AsyncPngWriter() {
    {
        const std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    notEmpty_.notify_all();
    notFull_.notify_all();
    for (std::thread& t : workers_) {
        if (t.joinable()) {
            t.join();
        }
    }
}

void AsyncPngWriter::rethrowLocked(std::unique_lock<std::mutex>& lock) {
    if (error_) {
        const std::exception_ptr e = error_;
        lock.unlock();
        std::rethrow_exception(e);
    }
}

void AsyncPngWriter::write(std::filesystem::path file, Image image) {
    std::unique_lock lock(mutex_);
    rethrowLocked(lock);
    if (stopping_) {
        throw InvalidInput("AsyncPngWriter: write(" + file.string() + ") after finish()");
    }
    notFull_.wait(lock, [this] { return queue_.size() < capacity_ || error_ != nullptr; });
    rethrowLocked(lock);
    queue_.push_back(Job{std::move(file), std::move(image)});
    lock.unlock();
    notEmpty_.notify_one();
}

void AsyncPngWriter::finish() {
    std::unique_lock lock(mutex_);
    stopping_ = true;
    lock.unlock();
    notEmpty_.notify_all();
    for (std::thread& t : workers_) {
        if (t.joinable()) {
            t.join();
        }
    }
    lock.lock();
    rethrowLocked(lock);
}

std::size_t AsyncPngWriter::written() const {
    const std::lock_guard lock(mutex_);
    return written_;
}

void AsyncPngWriter::run() {
    for (;;) {
        Job job;
        {
            std::unique_lock lock(mutex_);
            notEmpty_.wait(lock, [this] { return !queue_.empty() || stopping_; });
            if (queue_.empty()) {
                return; // stopping and drained
            }
            job = std::move(queue_.front());
            queue_.pop_front();
        }
        notFull_.notify_one();
        std::exception_ptr failure;
        try {
            writePng(job.file, job.image);
        } catch (...) {
            failure = std::current_exception();
        }
        {
            const std::lock_guard lock(mutex_);
            if (failure) {
                if (!error_) {
                    error_ = failure;
                }
                queue_.clear(); // the run has failed: later frames would only be thrown away by the caller
            } else {
                ++written_;
            }
        }
        notFull_.notify_all();
    }
}

} // namespace facsmap
