// A host's use of the installed package: read a mesh, solve a deviation transfer on it, evaluate an AU curve and
// open a headless Vulkan context. Prints one line per step and exits non-zero on any failure.
#include <facsmap/animation/curve.hpp>
#include <facsmap/core/error.hpp>
#include <facsmap/gpu/context.hpp>
#include <facsmap/io/mesh_io.hpp>
#include <facsmap/transfer/deviation_transfer.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

int main(int argc, char** argv) {
    namespace fs = std::filesystem;
    const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::temp_directory_path();
    try {
        // A 4x4 grid of quads, written and read back through the installed OBJ reader.
        const fs::path obj = dir / "consumer_grid.obj";
        {
            std::ofstream out(obj);
            for (int y = 0; y < 5; ++y)
                for (int x = 0; x < 5; ++x) out << "v " << x << " " << y << " 0\n";
            for (int y = 0; y < 4; ++y)
                for (int x = 0; x < 4; ++x) {
                    const int a = 1 + y * 5 + x;
                    out << "f " << a << " " << a + 1 << " " << a + 6 << " " << a + 5 << "\n";
                }
        }
        const facsmap::Mesh grid = facsmap::readMesh(obj);
        const std::vector<facsmap::Triangle> triangles = grid.faces.triangulate(grid.positions);
        std::printf("read %zu vertices, %zu triangles\n", static_cast<std::size_t>(grid.positions.rows()),
                    triangles.size());

        // One AU: the middle vertex raised; the grid's corners anchor the system.
        facsmap::Positions shape = grid.positions;
        shape(12, 2) = 0.5;
        const std::vector<std::uint32_t> anchors = {0, 4, 20, 24};
        const facsmap::DeviationTransfer transfer(grid.positions, triangles, anchors);
        const facsmap::TransferSource source(grid.positions, triangles);
        const facsmap::TransferResult result = transfer.transfer(source, std::vector<facsmap::Positions>{shape});
        const double lift = result.displacements.at(0)(12, 2);
        std::printf("transfer: middle vertex moved %.3f (residual %.2e)\n", lift, result.solveResidual);
        if (!(lift > 0.1)) return 1;

        facsmap::CurveParams p;
        p.peakAmplitude = 0.8;
        const facsmap::AuCurve curve(p, "AU12");
        std::printf("curve at peak: %.3f\n", curve.value(p.peakLatency));
        if (curve.value(p.peakLatency) != 0.8) return 1;

        facsmap::Context context;
        std::printf("vulkan device: %s\n", context.deviceName().c_str());
    } catch (const facsmap::Error& e) {
        std::fprintf(stderr, "consumer: %s\n", e.what());
        return 1;
    }
    return 0;
}
