// libFuzzer target: the PLY reader (ASCII and both binary encodings) on a file holding the input.
#include "fuzz_support.hpp"

#include "facsmap/io/ply_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::filesystem::path file = facsmap::fuzz::inputFile(".ply");
    facsmap::fuzz::refusalsOnly([&] {
        const facsmap::Mesh mesh = facsmap::readPly(facsmap::fuzz::writeInput(file, data, size));
        mesh.validate("fuzz.ply");
        (void)mesh.triangles();
    });
    return 0;
}
