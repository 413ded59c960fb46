// libFuzzer target: the landmarks JSON reader on a file holding the input.
#include "fuzz_support.hpp"

#include "facsmap/io/landmarks_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::filesystem::path file = facsmap::fuzz::inputFile(".json");
    facsmap::fuzz::refusalsOnly([&] { (void)facsmap::readLandmarks(facsmap::fuzz::writeInput(file, data, size)); });
    return 0;
}
