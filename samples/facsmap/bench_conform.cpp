// facsmap bench conform: the ICT skin template (11,248 vertices) conformed to a random ICT identity given as
// its skin mesh, as a 200k-point cloud and as a 1M-point cloud (surface samples, no normals). Figures: end to
// end seconds, seconds per stage (prepare, rigid, each nonrigid alpha, report) and per nonrigid iteration, and
// the size of the nonrigid factor (nonzeros, flops of one factorisation).

#include "bench_registry.hpp"

#include "facsmap/fixtures/surface_samples.hpp"
#include "facsmap/registration/conform.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/core/vertex_region.hpp"

#include <Eigen/Geometry>

#include <cstdio>
#include <iostream>
#include <random>
#include <sstream>

namespace facsmap::cli {

void benchConform(BenchEnv& env) {
    namespace fs = std::filesystem;
    if (!env.dataDir) {
        std::cerr << "bench conform: no data directory (set FACSMAP_DATA or pass --data); skipped\n";
        return;
    }
    const fs::path ict = *env.dataDir / "ict-facekit";
    // The landmark file is the project's own (data/landmarks), found beside the data or the working directory.
    fs::path landmarkFile;
    for (const fs::path& dir : {fs::current_path(), env.dataDir->parent_path().parent_path() / "main"}) {
        if (fs::is_regular_file(dir / "data/landmarks/ict_neutral.json")) {
            landmarkFile = dir / "data/landmarks/ict_neutral.json";
            break;
        }
    }
    if (landmarkFile.empty() || !fs::is_regular_file(ict / "generic_neutral_mesh.obj")) {
        std::cerr << "bench conform: needs " << (ict / "generic_neutral_mesh.obj").string()
                  << " and data/landmarks/ict_neutral.json (run from the source tree); skipped\n";
        return;
    }
    const Mesh neutral = readMesh(ict / "generic_neutral_mesh.obj");
    const Landmarks landmarks = readLandmarks(landmarkFile);
    Mesh identity = neutral;
    std::mt19937 rng(20240611);
    std::normal_distribution<double> weight(0.0, 1.0);
    for (int k = 0; k < 10; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "identity%03d.obj", k);
        const Mesh mode = readMesh(ict / "identities" / name);
        identity.positions += weight(rng) * (mode.positions - neutral.positions);
    }
    const auto skinRegion = parseVertexRanges("0-11247", neutral.vertexCount());
    const Mesh skin = cutToVertices(identity, skinRegion).mesh;
    Landmarks pointLandmarks;
    pointLandmarks.units = "cm";
    for (const auto& [name, l] : landmarks.byName) {
        pointLandmarks.byName[name].position = skin.positions.row(*l.vertex).transpose();
    }

    struct Case {
        std::string name;
        Mesh target;
        const Landmarks* targetLandmarks;
    };
    std::vector<Case> cases;
    cases.push_back({"ict-mesh", skin, &landmarks});
    cases.push_back({"cloud-200k", sampleSurface(skin, env.quick ? 50000 : 200000, 1), &pointLandmarks});
    if (!env.quick) {
        cases.push_back({"cloud-1M", sampleSurface(skin, 1000000, 2), &pointLandmarks});
    }
    ConformOptions options;
    options.region = skinRegion;
    const std::string device = "cpu";
    for (const Case& c : cases) {
        ConformResult last;
        MeasureOptions m;
        m.repetitions = 1;
        m.fixedIterations = 1; // one fit is seconds of work
        const Timing t = measure(
            "conform/" + c.name,
            [&](benchmark::State& state) {
                for (auto _ : state) {
                    last = conformTemplate(neutral, landmarks, c.target, *c.targetLandmarks, options);
                }
            },
            m);
        const RegistrationReport& r = last.report;
        env.report.add({"conform", c.name, "end_to_end_s", t.median, "s", device});
        env.report.add({"conform", c.name, "prepare_s", r.secondsPrepare, "s", device});
        env.report.add({"conform", c.name, "rigid_s", r.secondsRigid, "s", device});
        env.report.add({"conform", c.name, "nonrigid_s", r.secondsNonrigid, "s", device});
        env.report.add({"conform", c.name, "nonrigid_analyse_s", r.nonrigid.analyseSeconds, "s", device});
        env.report.add({"conform", c.name, "report_s", r.secondsReport, "s", device});
        env.report.add({"conform", c.name, "factor_nonzeros", r.nonrigid.factorNonzeros, "1", device});
        env.report.add({"conform", c.name, "factor_gflop", 1e-9 * r.nonrigid.factorFlops, "GFlop", device});
        double query = 0.0;
        double factor = 0.0;
        double solve = 0.0;
        std::size_t iterations = 0;
        std::size_t rejected = 0; // Anderson extrapolations that raised the energy
        int factorisations = 0;
        for (const NonrigidStage& s : r.nonrigid.stages) {
            std::ostringstream stage;
            stage << "stage_alpha_" << s.alpha << "_s";
            env.report.add({"conform", c.name, stage.str(), s.seconds, "s", device});
            for (const NonrigidIteration& it : s.iterations) {
                query += it.querySeconds;
                factor += it.factorSeconds;
                solve += it.solveSeconds;
                rejected += it.extrapolationRejected ? 1 : 0;
            }
            iterations += s.iterations.size();
            factorisations += s.factorisations;
        }
        const double its = static_cast<double>(std::max<std::size_t>(1, iterations));
        env.report.add({"conform", c.name, "nonrigid_iterations", static_cast<double>(iterations), "1", device});
        env.report.add({"conform", c.name, "factorisations", static_cast<double>(factorisations), "1", device});
        env.report.add({"conform", c.name, "extrapolations_rejected", static_cast<double>(rejected), "1", device});
        env.report.add({"conform", c.name, "iteration_query_ms", 1e3 * query / its, "ms", device});
        env.report.add(
            {"conform", c.name, "factorisation_ms", 1e3 * factor / std::max(1, factorisations), "ms", device});
        env.report.add({"conform", c.name, "iteration_solve_ms", 1e3 * solve / its, "ms", device});
        env.report.add({"conform", c.name, "surface_rms", r.distance.rms, "cm", device});
    }
}

} // namespace facsmap::cli
