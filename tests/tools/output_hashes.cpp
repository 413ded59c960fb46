// facsmap_output_hashes DATA_DIR [--quick]: FNV-1a hashes of the outputs a refactor must leave bit for bit unchanged,
// on the benchmark's own inputs (bench_transfer.cpp): the 35 ICT-FaceKit AU displacements transferred onto the seeded
// identity target, and the binding of 1M points scattered on and near that target (200k with --quick). Run it before
// and after a change that should not change results and compare the lines; it asserts nothing itself.

#include "facsmap/transfer/deviation_transfer.hpp"
#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/binding/surface_binding.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <random>
#include <string>
#include <vector>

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
    namespace fs = std::filesystem;
    if (argc < 2) {
        std::cerr << "usage: facsmap_output_hashes DATA_DIR [--quick]\n";
        return 2;
    }
    const fs::path ict = fs::path(argv[1]) / "ict-facekit";
    const bool quick = argc > 2 && std::strcmp(argv[2], "--quick") == 0;
    try {
        constexpr Eigen::Index skin = 11248;
        const Mesh neutralMesh = readMesh(ict / "generic_neutral_mesh.obj");
        const Positions neutral = neutralMesh.positions.topRows(skin);
        Faces faces;
        for (std::size_t f = 0; f < neutralMesh.faces.size(); ++f) {
            const auto v = neutralMesh.faces[f];
            if (std::all_of(v.begin(), v.end(), [](std::uint32_t i) { return i < skin; })) faces.add(v);
        }
        const std::vector<Triangle> triangles = faces.triangulate(neutral);
        std::vector<fs::path> files;
        for (const auto& entry : fs::directory_iterator(ict / "expressions")) {
            if (isMeshFile(entry.path())) files.push_back(entry.path());
        }
        std::sort(files.begin(), files.end());
        std::vector<Positions> shapes;
        for (const fs::path& f : files) shapes.push_back(readMesh(f).positions.topRows(skin));
        const double weights[10] = {0.12573022, -0.13210486, 0.64042265, 0.10490012,  -0.53566937,
                                    0.36159505, 1.30400005,  0.94708096, -0.70373524, -1.26542147};
        Positions target = neutral;
        for (int k = 0; k < 10; ++k) {
            char name[32];
            std::snprintf(name, sizeof(name), "identity%03d.obj", k);
            if (fs::is_regular_file(ict / "identities" / name)) {
                target += weights[k] * (readMesh(ict / "identities" / name).positions.topRows(skin) - neutral);
            }
        }
        const auto anchors = stillVertices(neutral, shapes, 1e-3);
        const DeviationTransfer transfer(target, triangles, anchors);
        const TransferSource source(neutral, triangles, DeviationTransferOptions{}.oneRing);
        const TransferResult result = transfer.transfer(source, shapes);
        Fnv displacements;
        for (const Positions& d : result.displacements) displacements.add(d.data(), sizeof(double) * d.size());
        std::printf("ict_35_au_displacements %016llx\n", static_cast<unsigned long long>(displacements.h));

        const std::size_t count = quick ? 200000 : 1000000;
        Mesh templateMesh;
        templateMesh.positions = target;
        for (const Triangle& t : triangles) templateMesh.faces.add({t[0], t[1], t[2]});
        const Positions templateNormals = vertexNormals(target, triangles);
        Positions dense(static_cast<Eigen::Index>(count), 3);
        std::mt19937 rng(11);
        std::uniform_int_distribution<std::size_t> pickTriangle(0, triangles.size() - 1);
        std::uniform_real_distribution<double> unit(0.0, 1.0);
        std::normal_distribution<double> offset(0.0, 0.05);
        for (Eigen::Index i = 0; i < dense.rows(); ++i) {
            const Triangle& t = triangles[pickTriangle(rng)];
            double u = unit(rng), v = unit(rng);
            if (u + v > 1.0) {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            const Eigen::RowVector3d n =
                (templateNormals.row(t[0]) + templateNormals.row(t[1]) + templateNormals.row(t[2])).normalized();
            dense.row(i) =
                (1 - u - v) * target.row(t[0]) + u * target.row(t[1]) + v * target.row(t[2]) + offset(rng) * n;
        }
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
