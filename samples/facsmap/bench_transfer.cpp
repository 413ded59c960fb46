// facsmap bench transfer: deviation transfer on the ICT template (skin region 0..11247, 35 expression shapes) onto a
// same-topology identity target, and binding a 1M-point dense target to it.

#include "bench_registry.hpp"

#include "facsmap/transfer/deviation_transfer.hpp"
#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/rig/rig_file.hpp"
#include "facsmap/binding/surface_binding.hpp"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <random>
#include <span>
#include <vector>

namespace facsmap::cli {

void benchTransfer(BenchEnv& env) {
    namespace fs = std::filesystem;
    if (!env.dataDir) {
        std::cerr << "bench transfer: no data directory (set FACSMAP_DATA or pass --data); skipped\n";
        return;
    }
    const fs::path ict = *env.dataDir / "ict-facekit";
    if (!fs::is_regular_file(ict / "generic_neutral_mesh.obj") || !fs::is_directory(ict / "expressions") ||
        !fs::is_directory(ict / "identities")) {
        std::cerr << "bench transfer: " << ict.string()
                  << " lacks the ICT neutral, expressions or identities; skipped\n";
        return;
    }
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
    // The peer target: 10 identity modes, w = numpy default_rng(0).standard_normal(10).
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
    const std::string device = "cpu";
    const std::string caseName = "ict-" + std::to_string(skin) + "v-" + std::to_string(shapes.size()) + "au";
    MeasureOptions options;
    options.repetitions = env.quick ? 2 : 5;
    options.minTimeSeconds = env.quick ? 0.05 : 0.3;
    MeasureOptions slow = options;
    slow.fixedIterations = 1;

    const DeviationTransferOptions defaults;
    const Timing factor = measure(
        "transfer/factor",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                DeviationTransfer transfer(target, triangles, anchors, defaults);
                benchmark::DoNotOptimize(&transfer);
            }
        },
        slow);
    DeviationTransferOptions withNormals = defaults;
    withNormals.normalWeight = 1.0;
    const Timing factorNormals = measure(
        "transfer/factor-normal-term",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                DeviationTransfer transfer(target, triangles, anchors, withNormals);
                benchmark::DoNotOptimize(&transfer);
            }
        },
        slow);
    env.report.add(
        {"transfer", caseName + "-normal-term", "build_and_factor_ms", factorNormals.median * 1e3, "ms", device});

    const DeviationTransfer transfer(target, triangles, anchors, defaults);
    env.report.add({"transfer", caseName + "-" + transfer.solver().backend(), "build_and_factor_ms",
                    factor.median * 1e3, "ms", device});
    {
        // The other backend, same system: CHOLMOD (Automatic) against the default Eigen SimplicialLDLT where both exist.
        DeviationTransferOptions eigenOptions = defaults;
        eigenOptions.solverBackend = SolverBackend::Automatic;
        const Timing eigenFactor = measure(
            "transfer/factor-eigen",
            [&](benchmark::State& state) {
                for (auto _ : state) {
                    DeviationTransfer t(target, triangles, anchors, eigenOptions);
                    benchmark::DoNotOptimize(&t);
                }
            },
            slow);
        const DeviationTransfer eigenTransfer(target, triangles, anchors, eigenOptions);
        env.report.add({"transfer", caseName + "-" + eigenTransfer.solver().backend(), "build_and_factor_ms",
                        eigenFactor.median * 1e3, "ms", device});
        const TransferSource eigenSource(neutral, triangles, defaults.oneRing);
        const Timing eigenAll = measure(
            "transfer/all-aus-eigen",
            [&](benchmark::State& state) {
                for (auto _ : state) {
                    TransferResult result = eigenTransfer.transfer(eigenSource, shapes);
                    benchmark::DoNotOptimize(result.displacements.data());
                }
            },
            slow);
        env.report.add({"transfer", caseName + "-" + eigenTransfer.solver().backend(), "all_aus_ms",
                        eigenAll.median * 1e3, "ms", device});
        const Eigen::MatrixXd rhs = Eigen::MatrixXd::Ones(static_cast<Eigen::Index>(neutral.rows()),
                                                          3 * static_cast<Eigen::Index>(shapes.size()));
        for (const DeviationTransfer* t : {&transfer, &eigenTransfer}) {
            const Timing solve = measure(
                "transfer/solve-" + t->solver().backend(),
                [&](benchmark::State& state) {
                    for (auto _ : state) {
                        Eigen::MatrixXd x = t->solver().solve(rhs);
                        benchmark::DoNotOptimize(x.data());
                    }
                },
                slow);
            env.report.add({"transfer", caseName + "-" + t->solver().backend(), "solve_105_columns_ms",
                            solve.median * 1e3, "ms", device});
        }
    }
    const Timing prepare = measure(
        "transfer/prepare-source",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferSource source(neutral, triangles, defaults.oneRing);
                benchmark::DoNotOptimize(&source);
            }
        },
        slow);
    env.report.add({"transfer", caseName, "prepare_source_ms", prepare.median * 1e3, "ms", device});
    const TransferSource source(neutral, triangles, defaults.oneRing);
    // Several iterations per repetition (0.1 s each): "each further AU" is a difference of two timings, and one
    // iteration per repetition left it at the mercy of this VM's noise.
    const Timing all = measure(
        "transfer/all-aus",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result = transfer.transfer(source, shapes);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    env.report.add({"transfer", caseName, "all_aus_ms", all.median * 1e3, "ms", device});
    // A batch over many targets prepares the source's transforms once (SourceTransforms); a further target then
    // costs its right-hand sides and the back-substitution only.
    const Timing prepareTransforms = measure(
        "transfer/prepare-source-transforms",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                SourceTransforms prepared(source, shapes, defaults.transformSmoothing, defaults.threads);
                benchmark::DoNotOptimize(&prepared);
            }
        },
        slow);
    env.report.add(
        {"transfer", caseName, "prepare_source_transforms_ms", prepareTransforms.median * 1e3, "ms", device});
    const SourceTransforms prepared(source, shapes, defaults.transformSmoothing, defaults.threads);
    const Timing perTarget = measure(
        "transfer/all-aus-prepared-source",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result = transfer.transfer(source, prepared, shapes);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    env.report.add({"transfer", caseName, "all_aus_prepared_source_ms", perTarget.median * 1e3, "ms", device});
    const SourceTransforms preparedOne(source, std::span<const Positions>(shapes.data(), 1),
                                       defaults.transformSmoothing, defaults.threads);
    const Timing perTargetOne = measure(
        "transfer/one-au-prepared-source",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result =
                    transfer.transfer(source, preparedOne, std::span<const Positions>(shapes.data(), 1));
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    // The same marginal cost once a batch has prepared the source: right-hand side and back-substitution only.
    if (shapes.size() > 1) {
        env.report.add({"transfer", caseName, "further_au_prepared_source_ms",
                        (perTarget.median - perTargetOne.median) * 1e3 / static_cast<double>(shapes.size() - 1), "ms",
                        device});
    }
    const std::span<const Positions> one(shapes.data(), 1);
    const Timing perAu = measure(
        "transfer/one-au",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result = transfer.transfer(source, one);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    env.report.add({"transfer", caseName, "per_au_ms", perAu.median * 1e3, "ms", device});
    // What each further AU adds to a call that transfers all of them (the "each further AU").
    if (shapes.size() > 1) {
        env.report.add({"transfer", caseName, "further_au_ms",
                        (all.median - perAu.median) * 1e3 / static_cast<double>(shapes.size() - 1), "ms", device});
    }

    // The peer's way: build and factor the system again for every AU.
    const std::size_t refactorCount = env.quick ? 5 : shapes.size();
    const Timing refactor = measure(
        "transfer/refactor-per-au",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                for (std::size_t k = 0; k < refactorCount; ++k) {
                    DeviationTransfer again(target, triangles, anchors, defaults);
                    TransferResult result = again.transfer(source, std::span<const Positions>(shapes.data() + k, 1));
                    benchmark::DoNotOptimize(result.displacements.data());
                }
            }
        },
        slow);
    const double refactorAll =
        refactor.median * static_cast<double>(shapes.size()) / static_cast<double>(refactorCount);
    env.report.add({"transfer", caseName, "refactor_per_au_all_ms", refactorAll * 1e3, "ms", device});
    env.report.add(
        {"transfer", caseName, "speedup_vs_refactor_per_au", refactorAll / (factor.median + all.median), "x", device});

    // Binding a dense target: 1M points scattered on and near the template surface (seeded).
    const std::size_t count = env.quick ? 200000 : 1000000;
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
        dense.row(i) = (1 - u - v) * target.row(t[0]) + u * target.row(t[1]) + v * target.row(t[2]) + offset(rng) * n;
    }
    const std::string denseCase = "dense-" + std::to_string(count / 1000) + "k";
    Binding binding;
    const Timing bind = measure(
        "transfer/bind",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                binding = bindToSurface(templateMesh, dense);
                benchmark::DoNotOptimize(binding.points.data());
            }
        },
        slow);
    env.report.add({"transfer", denseCase, "bind_ms", bind.median * 1e3, "ms", device});
    const TransferResult result = transfer.transfer(source, one);
    const Positions deformed = target + result.displacements[0];
    const Positions deformedNormals = vertexNormals(deformed, binding.templateTriangles);
    const Positions restNormals = vertexNormals(target, binding.templateTriangles);
    Positions outPositions, outNormals;
    const Timing apply = measure(
        "transfer/apply-binding",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                applyBinding(binding, dense, Positions(), target, restNormals, deformed, deformedNormals, outPositions,
                             outNormals);
                benchmark::DoNotOptimize(outPositions.data());
            }
        },
        options);
    env.report.add({"transfer", denseCase, "apply_binding_cpu_ms", apply.median * 1e3, "ms", device});

    // The rig of that dense target (point cloud, 35 template-space displacement sets): how fast it loads.
    Rig rig;
    rig.target.positions = dense;
    rig.templateNeutral = target;
    rig.binding = binding;
    const TransferResult everything = transfer.transfer(source, shapes);
    rig.shapeDisplacements = everything.displacements;
    for (const fs::path& f : files) rig.shapeNames.push_back(f.stem().string());
    const fs::path rigFile =
        fs::temp_directory_path() / ("facsmap-bench-" + std::to_string(std::random_device{}()) + ".facsrig");
    writeRig(rigFile, rig);
    const double rigBytes = static_cast<double>(fs::file_size(rigFile));
    const Timing load = measure(
        "transfer/read-rig",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                Rig loaded = readRig(rigFile);
                benchmark::DoNotOptimize(loaded.binding.points.data());
            }
        },
        options);
    fs::remove(rigFile);
    env.report.add({"transfer", denseCase, "rig_MB", rigBytes / 1e6, "MB", device});
    env.report.add({"transfer", denseCase, "read_rig_ms", load.median * 1e3, "ms", device});
}

} // namespace facsmap::cli
