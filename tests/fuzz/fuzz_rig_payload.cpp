// libFuzzer target, structure-aware: the input is a rig's section count (4 bytes, little endian) and payload, and the
// target writes the valid header around it (magic, version, payload size and the payload's checksum), so every
// mutation reaches the section parser instead of stopping at the checksum.
#include "fuzz_support.hpp"

#include "facsmap/core/checksum.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <cstring>
#include <vector>

namespace {

template <typename T> void put(std::vector<std::uint8_t>& out, T value) {
    for (std::size_t b = 0; b < sizeof(T); ++b) {
        out.push_back(static_cast<std::uint8_t>(static_cast<std::uint64_t>(value) >> (8 * b)));
    }
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::filesystem::path file = facsmap::fuzz::inputFile(".facsrig");
    if (size < 4) {
        return 0;
    }
    std::uint32_t sections = 0;
    for (int b = 0; b < 4; ++b) {
        sections |= static_cast<std::uint32_t>(data[b]) << (8 * b);
    }
    const std::span<const std::uint8_t> payload(data + 4, size - 4);
    std::vector<std::uint8_t> bytes = {'F', 'A', 'C', 'S', 'R', 'I', 'G', 0};
    put(bytes, facsmap::kRigFileVersion);
    put(bytes, sections);
    put(bytes, static_cast<std::uint64_t>(payload.size()));
    put(bytes, facsmap::checksum64(payload));
    bytes.insert(bytes.end(), payload.begin(), payload.end());
    facsmap::fuzz::refusalsOnly(
        [&] { (void)facsmap::readRig(facsmap::fuzz::writeInput(file, bytes.data(), bytes.size())); });
    return 0;
}
