// facsmap_output_hashes DATA_DIR [--quick]: FNV-1a hashes of the outputs a refactor must leave bit for bit unchanged,
// on the benchmark's own inputs (fixtures/ict_bench_case.hpp): the 35 ICT-FaceKit AU displacements transferred onto the seeded
// identity target, and the binding of 1M points scattered on and near that target (200k with --quick). Run it before
// and after a change that should not change results and compare the lines; it asserts nothing itself.

#include "facsmap/binding/surface_binding.hpp"
#include "facsmap/fixtures/ict_bench_case.hpp"
#include "facsmap/transfer/deviation_transfer.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <iostream>

namespace {

struct Fnv {
    std::uint64_t h = 1469598103934665603ull;
    void add(const void* data, std::size_t bytes) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (std::size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
    }
};

} // namespace

int main(int argc, char** argv) {
    using namespace facsmap;
    if (argc < 2) {
        std::cerr << "usage: facsmap_output_hashes DATA_DIR [--quick]\n";
        return 2;
    }
    const bool quick = argc > 2 && std::strcmp(argv[2], "--quick") == 0;
    try {
        const IctBenchCase in = loadIctBenchCase(argv[1]);
        const DeviationTransfer transfer(in.target, in.triangles, in.anchors);
        const TransferSource source(in.neutral, in.triangles, DeviationTransferOptions{}.oneRing);
        const TransferResult result = transfer.transfer(source, in.shapes);
        Fnv displacements;
        for (const Positions& d : result.displacements) displacements.add(d.data(), sizeof(double) * d.size());
        std::printf("ict_35_au_displacements %016llx\n", static_cast<unsigned long long>(displacements.h));

        const std::size_t count = quick ? 200000 : 1000000;
        Mesh templateMesh;
        templateMesh.positions = in.target;
        for (const Triangle& t : in.triangles) templateMesh.faces.add({t[0], t[1], t[2]});
        const Positions dense = scatterNearSurface(in.target, in.triangles, count);
        const Binding binding = bindToSurface(templateMesh, dense);
        Fnv bound;
        for (const BoundPoint& p : binding.points) {
            bound.add(&p.triangle, sizeof p.triangle);
            bound.add(&p.b1, sizeof p.b1);
            bound.add(&p.b2, sizeof p.b2);
            bound.add(&p.offset, sizeof p.offset);
            bound.add(&p.weight, sizeof p.weight);
        }
        for (const Triangle& t : binding.templateTriangles) bound.add(t.data(), sizeof(std::uint32_t) * 3);
        std::printf("binding_%zuk_points %016llx\n", count / 1000, static_cast<unsigned long long>(bound.h));
    } catch (const std::exception& e) {
        std::cerr << "facsmap_output_hashes: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
