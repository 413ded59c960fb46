// libFuzzer target: the OBJ parser (in memory, as readObj parses a file it has read), then what a reader of the mesh
// does next: validation and triangulation.
#include "fuzz_support.hpp"

#include "facsmap/io/obj_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    facsmap::fuzz::refusalsOnly([&] {
        const facsmap::Mesh mesh = facsmap::parseObj(facsmap::fuzz::text(data, size), "fuzz.obj");
        mesh.validate("fuzz.obj");
        (void)mesh.triangles();
    });
    return 0;
}
