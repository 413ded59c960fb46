// facsmap bench io: how long reading the source face takes (ICT neutral and its 35 expression shapes).

#include "bench_registry.hpp"

#include "facsmap/io/mesh_io.hpp"

#include <algorithm>
#include <iostream>
#include <vector>

namespace facsmap::cli {

void benchIo(BenchEnv& env) {
    namespace fs = std::filesystem;
    if (!env.dataDir) {
        std::cerr << "bench io: no data directory (set FACSMAP_DATA or pass --data); skipped\n";
        return;
    }
    const fs::path ict = *env.dataDir / "ict-facekit";
    const fs::path neutral = ict / "generic_neutral_mesh.obj";
    std::vector<fs::path> expressions;
    if (fs::is_directory(ict / "expressions")) {
        for (const auto& entry : fs::directory_iterator(ict / "expressions")) {
            if (isMeshFile(entry.path())) expressions.push_back(entry.path());
        }
    }
    std::sort(expressions.begin(), expressions.end());
    if (!fs::is_regular_file(neutral) || expressions.empty()) {
        std::cerr << "bench io: " << ict.string() << " lacks the ICT neutral or expressions; skipped\n";
        return;
    }
    const std::string device = "cpu";
    MeasureOptions options;
    options.repetitions = env.quick ? 2 : 5;
    options.minTimeSeconds = env.quick ? 0.05 : 0.3;

    const double neutralBytes = static_cast<double>(fs::file_size(neutral));
    const Timing one = measure(
        "io/ict-neutral",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                Mesh mesh = readMesh(neutral);
                benchmark::DoNotOptimize(mesh.positions.data());
            }
        },
        options);
    env.report.add({"io", "ict-neutral", "read_ms", one.median * 1e3, "ms", device});
    env.report.add({"io", "ict-neutral", "read_MBps", neutralBytes / one.median / 1e6, "MB/s", device});

    double allBytes = 0.0;
    for (const fs::path& file : expressions) allBytes += static_cast<double>(fs::file_size(file));
    MeasureOptions allOptions = options;
    allOptions.minTimeSeconds = 0.01; // one pass is already ~1 s of work: one iteration per repetition
    const Timing all = measure(
        "io/ict-expressions",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                for (const fs::path& file : expressions) {
                    Mesh mesh = readMesh(file);
                    benchmark::DoNotOptimize(mesh.positions.data());
                }
            }
        },
        allOptions);
    // The same files through readMeshes, on the cores (what `facsmap transfer` does with a source's frames).
    const Timing parallel = measure(
        "io/ict-expressions-on-the-cores",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                std::vector<Mesh> meshes = readMeshes(expressions);
                benchmark::DoNotOptimize(meshes.data());
            }
        },
        allOptions);
    const std::string caseName = "ict-" + std::to_string(expressions.size()) + "-expressions";
    env.report.add({"io", caseName, "read_s", all.median, "s", device});
    env.report.add({"io", caseName, "read_MBps", allBytes / all.median / 1e6, "MB/s", device});
    env.report.add({"io", caseName, "read_on_the_cores_s", parallel.median, "s", device});
}

} // namespace facsmap::cli
