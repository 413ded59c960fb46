#include "facsmap/core/checksum.hpp"

#include "facsmap/core/error.hpp"

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <vector>

namespace facsmap {
namespace {

constexpr std::uint64_t kPrime = 1099511628211ULL;

std::uint64_t step(std::uint64_t lane, std::uint64_t word) {
    lane = (lane ^ word) * kPrime;
    return lane ^ (lane >> 29);
}

// The running state of checksum64 over a stream: whole 32-byte blocks go through the lanes, the tail is kept until
// the end (it is hashed differently).
class Checksummer {
  public:
    void add(const std::uint8_t* data, std::size_t size) {
        size_ += size;
        if (!tail_.empty()) {
            const std::size_t take = std::min(size, 32 - tail_.size());
            tail_.insert(tail_.end(), data, data + take);
            data += take;
            size -= take;
            if (tail_.size() < 32) {
                return;
            }
            block(tail_.data());
            tail_.clear();
        }
        std::size_t at = 0;
        for (; at + 32 <= size; at += 32) {
            block(data + at);
        }
        tail_.assign(data + at, data + size);
    }

    std::uint64_t finish() const {
        std::uint64_t hash = size_;
        std::size_t at = 0;
        for (; at + 8 <= tail_.size(); at += 8) {
            std::uint64_t word;
            std::memcpy(&word, tail_.data() + at, sizeof(word));
            hash = step(hash, word);
        }
        for (; at < tail_.size(); ++at) {
            hash = step(hash, tail_[at]);
        }
        for (std::uint64_t lane : lanes_) {
            hash = step(hash, lane);
        }
        return hash;
    }

  private:
    void block(const std::uint8_t* data) {
        std::uint64_t words[4];
        std::memcpy(words, data, sizeof(words));
        for (int k = 0; k < 4; ++k) {
            lanes_[k] = step(lanes_[k], words[k]);
        }
    }

    std::array<std::uint64_t, 4> lanes_{14695981039346656037ULL, 0x9E3779B97F4A7C15ULL, 0xC2B2AE3D27D4EB4FULL,
                                        0x165667B19E3779F9ULL};
    std::vector<std::uint8_t> tail_;
    std::uint64_t size_ = 0;
};

} // namespace

std::uint64_t checksum64(std::span<const std::uint8_t> bytes) noexcept {
    Checksummer sum;
    sum.add(bytes.data(), bytes.size());
    return sum.finish();
}

std::uint64_t fileChecksum(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        throw IoError(file, std::string("cannot open for reading: ") + std::strerror(errno));
    }
    Checksummer sum;
    std::vector<char> buffer(1 << 20);
    while (in) {
        in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
        sum.add(reinterpret_cast<const std::uint8_t*>(buffer.data()), static_cast<std::size_t>(in.gcount()));
    }
    if (in.bad()) {
        throw IoError(file, "read failed");
    }
    return sum.finish();
}

std::string checksumHex(std::uint64_t checksum) {
    char text[17];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(checksum));
    return text;
}

} // namespace facsmap
