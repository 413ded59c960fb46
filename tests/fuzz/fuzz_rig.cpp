// libFuzzer target: the rig reader on raw bytes (header, version, sizes and checksum as the input has them).
#include "fuzz_support.hpp"

#include "facsmap/rig/rig_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::filesystem::path file = facsmap::fuzz::inputFile(".facsrig");
    facsmap::fuzz::refusalsOnly([&] { (void)facsmap::readRig(facsmap::fuzz::writeInput(file, data, size)); });
    return 0;
}
