// facsmap bench transfer: deviation transfer on the ICT template (skin region 0..11247, 35 expression shapes) onto a
// same-topology identity target, and binding a 1M-point dense target to it.

#include "bench_registry.hpp"

#include "facsmap/transfer/deviation_transfer.hpp"
#include "facsmap/transfer/transfer_cache.hpp"
#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/rig/rig_file.hpp"
#include "facsmap/binding/surface_binding.hpp"
#include "facsmap/fixtures/ict_bench_case.hpp"

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <vector>

namespace facsmap::cli {

namespace {

namespace fs = std::filesystem;

const std::string kDevice = "cpu";

// The bench's inputs (fixtures/ict_bench_case.hpp) and the name of its case.
struct TransferInputs : IctBenchCase {
    std::string caseName;
};

// The inputs from the data directory; none (with a message) when it lacks them.
std::optional<TransferInputs> loadInputs(const BenchEnv& env) {
    if (!env.dataDir) {
        std::cerr << "bench transfer: no data directory (set FACSMAP_DATA or pass --data); skipped\n";
        return std::nullopt;
    }
    if (!hasIctBenchCase(*env.dataDir)) {
        std::cerr << "bench transfer: " << (*env.dataDir / "ict-facekit").string()
                  << " lacks the ICT neutral, expressions or identities; skipped\n";
        return std::nullopt;
    }
    TransferInputs in{loadIctBenchCase(*env.dataDir), {}};
    in.caseName = "ict-" + std::to_string(in.neutral.rows()) + "v-" + std::to_string(in.shapes.size()) + "au";
    return in;
}

// Building and factoring the transfer system, with and without the curvature-normal term (the latter reported
// here; the default's line needs the backend's name, so the caller reports it). Returns the default's timing.
Timing benchFactor(BenchEnv& env, const TransferInputs& in, const MeasureOptions& slow) {
    const DeviationTransferOptions defaults;
    const Timing factor = measure(
        "transfer/factor",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                DeviationTransfer transfer(in.target, in.triangles, in.anchors, defaults);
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
                DeviationTransfer transfer(in.target, in.triangles, in.anchors, withNormals);
                benchmark::DoNotOptimize(&transfer);
            }
        },
        slow);
    env.report.add(
        {"transfer", in.caseName + "-normal-term", "build_and_factor_ms", factorNormals.median * 1e3, "ms", kDevice});
    return factor;
}

// The other backend, same system: CHOLMOD (Automatic) against the default Eigen SimplicialLDLT where both exist;
// factor, all AUs and a 105-column solve of each.
void benchBackends(BenchEnv& env, const TransferInputs& in, const DeviationTransfer& transfer,
                   const MeasureOptions& slow) {
    const DeviationTransferOptions defaults;
    DeviationTransferOptions eigenOptions = defaults;
    eigenOptions.solverBackend = SolverBackend::Automatic;
    const Timing eigenFactor = measure(
        "transfer/factor-eigen",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                DeviationTransfer t(in.target, in.triangles, in.anchors, eigenOptions);
                benchmark::DoNotOptimize(&t);
            }
        },
        slow);
    const DeviationTransfer eigenTransfer(in.target, in.triangles, in.anchors, eigenOptions);
    env.report.add({"transfer", in.caseName + "-" + eigenTransfer.solver().backend(), "build_and_factor_ms",
                    eigenFactor.median * 1e3, "ms", kDevice});
    const TransferSource eigenSource(in.neutral, in.triangles, defaults.oneRing);
    const Timing eigenAll = measure(
        "transfer/all-aus-eigen",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result = eigenTransfer.transfer(eigenSource, in.shapes);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        slow);
    env.report.add({"transfer", in.caseName + "-" + eigenTransfer.solver().backend(), "all_aus_ms",
                    eigenAll.median * 1e3, "ms", kDevice});
    const Eigen::MatrixXd rhs = Eigen::MatrixXd::Ones(static_cast<Eigen::Index>(in.neutral.rows()),
                                                      3 * static_cast<Eigen::Index>(in.shapes.size()));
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
        env.report.add({"transfer", in.caseName + "-" + t->solver().backend(), "solve_105_columns_ms",
                        solve.median * 1e3, "ms", kDevice});
    }
}

void benchPrepareSource(BenchEnv& env, const TransferInputs& in, const MeasureOptions& slow) {
    const DeviationTransferOptions defaults;
    const Timing prepare = measure(
        "transfer/prepare-source",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferSource source(in.neutral, in.triangles, defaults.oneRing);
                benchmark::DoNotOptimize(&source);
            }
        },
        slow);
    env.report.add({"transfer", in.caseName, "prepare_source_ms", prepare.median * 1e3, "ms", kDevice});
}

// All AUs and one AU, from the source alone and from its prepared transforms, and what each further AU adds.
// Returns the all-AU timing.
Timing benchPerAu(BenchEnv& env, const TransferInputs& in, const DeviationTransfer& transfer,
                  const TransferSource& source, const MeasureOptions& options, const MeasureOptions& slow) {
    const DeviationTransferOptions defaults;
    const std::vector<Positions>& shapes = in.shapes;
    const std::string& caseName = in.caseName;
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
    env.report.add({"transfer", caseName, "all_aus_ms", all.median * 1e3, "ms", kDevice});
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
        {"transfer", caseName, "prepare_source_transforms_ms", prepareTransforms.median * 1e3, "ms", kDevice});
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
    env.report.add({"transfer", caseName, "all_aus_prepared_source_ms", perTarget.median * 1e3, "ms", kDevice});
    const std::span<const Positions> one(shapes.data(), 1);
    const SourceTransforms preparedOne(source, one, defaults.transformSmoothing, defaults.threads);
    const Timing perTargetOne = measure(
        "transfer/one-au-prepared-source",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result = transfer.transfer(source, preparedOne, one);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    // The same marginal cost once a batch has prepared the source: right-hand side and back-substitution only.
    if (shapes.size() > 1) {
        env.report.add({"transfer", caseName, "further_au_prepared_source_ms",
                        (perTarget.median - perTargetOne.median) * 1e3 / static_cast<double>(shapes.size() - 1), "ms",
                        kDevice});
    }
    const Timing perAu = measure(
        "transfer/one-au",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                TransferResult result = transfer.transfer(source, one);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    env.report.add({"transfer", caseName, "per_au_ms", perAu.median * 1e3, "ms", kDevice});
    // What each further AU adds to a call that transfers all of them (the "each further AU").
    if (shapes.size() > 1) {
        env.report.add({"transfer", caseName, "further_au_ms",
                        (all.median - perAu.median) * 1e3 / static_cast<double>(shapes.size() - 1), "ms", kDevice});
    }
    return all;
}

// A further target of the same template and source in a batch (TransferCache): the system is built, but its
// factorisation and the source's transforms are the ones of the first target. Against a first target (build, factor
// and transfer from the source alone).
void benchFurtherTarget(BenchEnv& env, const TransferInputs& in, const Timing& factor, const Timing& all,
                        const MeasureOptions& options) {
    const DeviationTransferOptions defaults;
    TransferCache cache;
    (void)DeviationTransfer(in.target, in.triangles, in.anchors, defaults, &cache.factors());
    (void)cache.source(in.neutral, in.triangles, in.shapes, defaults);
    const Timing further = measure(
        "transfer/further-target-shared",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                const DeviationTransfer transfer(in.target, in.triangles, in.anchors, defaults, &cache.factors());
                const TransferCache::PreparedSource prepared =
                    cache.source(in.neutral, in.triangles, in.shapes, defaults);
                TransferResult result = transfer.transfer(*prepared.source, *prepared.transforms, in.shapes);
                benchmark::DoNotOptimize(result.displacements.data());
            }
        },
        options);
    env.report.add({"transfer", in.caseName, "further_target_shared_ms", further.median * 1e3, "ms", kDevice});
    env.report.add({"transfer", in.caseName, "first_target_ms", (factor.median + all.median) * 1e3, "ms", kDevice});
    env.report.add({"transfer", in.caseName, "speedup_further_target_shared",
                    (factor.median + all.median) / further.median, "x", kDevice});
}

// The peer's way: build and factor the system again for every AU; against one factorisation and all AUs.
void benchRefactorPerAu(BenchEnv& env, const TransferInputs& in, const TransferSource& source, const Timing& factor,
                        const Timing& all, const MeasureOptions& slow) {
    const DeviationTransferOptions defaults;
    const std::size_t refactorCount = env.quick ? 5 : in.shapes.size();
    const Timing refactor = measure(
        "transfer/refactor-per-au",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                for (std::size_t k = 0; k < refactorCount; ++k) {
                    DeviationTransfer again(in.target, in.triangles, in.anchors, defaults);
                    TransferResult result = again.transfer(source, std::span<const Positions>(in.shapes.data() + k, 1));
                    benchmark::DoNotOptimize(result.displacements.data());
                }
            }
        },
        slow);
    const double refactorAll =
        refactor.median * static_cast<double>(in.shapes.size()) / static_cast<double>(refactorCount);
    env.report.add({"transfer", in.caseName, "refactor_per_au_all_ms", refactorAll * 1e3, "ms", kDevice});
    env.report.add({"transfer", in.caseName, "speedup_vs_refactor_per_au", refactorAll / (factor.median + all.median),
                    "x", kDevice});
}

// Binding the dense points to the target as template, and applying that binding for one AU. Returns the binding.
Binding benchBinding(BenchEnv& env, const TransferInputs& in, const DeviationTransfer& transfer,
                     const TransferSource& source, const Positions& dense, const std::string& denseCase,
                     const MeasureOptions& options, const MeasureOptions& slow) {
    const Positions& target = in.target;
    Mesh templateMesh;
    templateMesh.positions = target;
    for (const Triangle& t : in.triangles) templateMesh.faces.add({t[0], t[1], t[2]});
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
    env.report.add({"transfer", denseCase, "bind_ms", bind.median * 1e3, "ms", kDevice});
    const TransferResult result = transfer.transfer(source, std::span<const Positions>(in.shapes.data(), 1));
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
    env.report.add({"transfer", denseCase, "apply_binding_cpu_ms", apply.median * 1e3, "ms", kDevice});
    return binding;
}

// The rig of the dense target (point cloud, the template-space displacements of every AU): its size and how fast
// it loads.
void benchRigRead(BenchEnv& env, const TransferInputs& in, const DeviationTransfer& transfer,
                  const TransferSource& source, const Positions& dense, const Binding& binding,
                  const std::string& denseCase, const MeasureOptions& options) {
    Rig rig;
    rig.target.positions = dense;
    rig.templateNeutral = in.target;
    rig.binding = binding;
    const TransferResult everything = transfer.transfer(source, in.shapes);
    rig.shapeDisplacements = everything.displacements;
    for (const fs::path& f : in.files) rig.shapeNames.push_back(f.stem().string());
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
    env.report.add({"transfer", denseCase, "rig_MB", rigBytes / 1e6, "MB", kDevice});
    env.report.add({"transfer", denseCase, "read_rig_ms", load.median * 1e3, "ms", kDevice});
}

} // namespace

void benchTransfer(BenchEnv& env) {
    const std::optional<TransferInputs> inputs = loadInputs(env);
    if (!inputs) return;
    const TransferInputs& in = *inputs;
    MeasureOptions options;
    options.repetitions = env.quick ? 2 : 5;
    options.minTimeSeconds = env.quick ? 0.05 : 0.3;
    MeasureOptions slow = options;
    slow.fixedIterations = 1;

    const DeviationTransferOptions defaults;
    const Timing factor = benchFactor(env, in, slow);
    const DeviationTransfer transfer(in.target, in.triangles, in.anchors, defaults);
    env.report.add({"transfer", in.caseName + "-" + transfer.solver().backend(), "build_and_factor_ms",
                    factor.median * 1e3, "ms", kDevice});
    benchBackends(env, in, transfer, slow);
    benchPrepareSource(env, in, slow);
    const TransferSource source(in.neutral, in.triangles, defaults.oneRing);
    const Timing all = benchPerAu(env, in, transfer, source, options, slow);
    benchRefactorPerAu(env, in, source, factor, all, slow);
    benchFurtherTarget(env, in, factor, all, options);

    // Binding a dense target: 1M points scattered on and near the template surface.
    const std::size_t count = env.quick ? 200000 : 1000000;
    const Positions dense = scatterNearSurface(in.target, in.triangles, count);
    const std::string denseCase = "dense-" + std::to_string(count / 1000) + "k";
    const Binding binding = benchBinding(env, in, transfer, source, dense, denseCase, options, slow);
    benchRigRead(env, in, transfer, source, dense, binding, denseCase, options);
}

} // namespace facsmap::cli
