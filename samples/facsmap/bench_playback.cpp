// facsmap bench playback: the Player (facsmap/playback/player.hpp) on dense targets of 100k, 1M and 4M vertices bound
// to a template with 35 AUs all active. Per case: GPU time per frame (timestamps, median), fps, bytes moved per frame,
// bandwidth against memcpy and against a plain vec4 copy shader moving the same bytes (same run), the speedup over a
// naive dense morph-target blend (every AU on every dense vertex, normals too) and over the CPU reference frame
// (frame_reference.hpp, all cores), and the rig's size against the dense morph targets. Each size is played twice:
// with the packed output (16 bytes a vertex) and, in the "-compact" case, PositionNormalCompact (8 bytes; its
// position_step is the quantisation step in template units).
// Template and dense targets: bench_dense_target.hpp (ICT-FaceKit skin with its 35 shapes, one AU per shape, all
// active; the synthetic face without the shared data).
// FACSMAP_PLAYBACK_CASES (comma-separated case names) restricts the run to those cases.

#include "bench_dense_target.hpp"
#include "bench_registry.hpp"

#include "facsmap/core/stopwatch.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/baselines/dense_morph.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/baselines/stream_copy.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/rig/frame_reference.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

namespace facsmap::cli {
namespace {

template <class Run> Timing gpuTiming(const std::string& name, Run&& runOnce, const MeasureOptions& options) {
    return measure(
        name,
        [&](benchmark::State& state) {
            for (auto _ : state) state.SetIterationTime(runOnce() * 1e-3);
        },
        options);
}

} // namespace

void benchPlayback(BenchEnv& env) {
    const Context context;
    const std::string device = context.deviceName();
    auto add = [&](const std::string& caseName, const std::string& metric, double value, const std::string& unit) {
        env.report.add({"playback", caseName, metric, value, unit, device});
    };
    MeasureOptions gpuOptions;
    gpuOptions.manualTime = true;
    gpuOptions.repetitions = env.quick ? 3 : 7;
    gpuOptions.minTimeSeconds = env.quick ? 0.05 : 0.3;

    const double memcpyBytesPerSecond = memcpyBandwidth();
    env.report.add({"playback", "memcpy", "bandwidth", memcpyBytesPerSecond / 1e9, "GB/s", "cpu"});

    const BenchTemplate templ = loadBenchTemplate(env);
    const std::vector<ActionUnit> aus = onePerShapeAus(templ); // one AU per shape: 35 AUs, all driven
    const std::vector<PackedCurve> curves = allActiveBenchCurves(aus.size());
    const float frameTime = 0.6f; // every AU at its peak
    std::fprintf(stderr, "playback: template %s, %lld vertices, %zu AUs\n", templ.name.c_str(),
                 static_cast<long long>(templ.mesh.positions.rows()), aus.size());

    struct Spec {
        std::string name;
        std::size_t vertices;
        PlayerVertexFormat format = PlayerVertexFormat::PositionNormalPacked;
    };
    // Each size with the packed output (16 bytes a vertex) and the compact one (8 bytes, "-compact").
    std::vector<Spec> specs;
    for (const auto& [name, vertices] :
         env.quick ? std::vector<std::pair<std::string, std::size_t>>{{"dense-100k", 100'000}}
                   : std::vector<std::pair<std::string, std::size_t>>{
                         {"dense-100k", 100'000}, {"dense-1M", 1'000'000}, {"dense-4M", 4'000'000}}) {
        specs.push_back({name, vertices});
        specs.push_back({name + "-compact", vertices, PlayerVertexFormat::PositionNormalCompact});
    }
    // FACSMAP_PLAYBACK_CASES=dense-1M,dense-1M-compact runs only the cases named (for A/B runs of one size).
    std::erase_if(specs, [](const Spec& s) { return !caseSelected("FACSMAP_PLAYBACK_CASES", s.name); });
    std::size_t rigVertices = 0;
    PlaybackRig rig;
    for (const Spec& spec : specs) {
        if (rigVertices != spec.vertices) { // the two formats of a size play the same rig
            rig = buildPlaybackRig(denseBenchRig(templ, spec.vertices));
            rigVertices = spec.vertices;
        }

        // The Player, two frames in flight.
        PlayerOptions options;
        options.format = spec.format;
        Player player(context, rig, options);
        player.setCurves(curves);
        std::vector<PlayerStepTimes> steps;
        auto frameMs = [&] {
            const PlayerFrame f = player.submit(frameTime);
            player.wait(f);
            steps.push_back(player.stepMilliseconds(f));
            return player.gpuMilliseconds(f);
        };
        (void)frameMs(); // the first dispatch compiles the shaders on lavapipe
        steps.clear();
        const Timing gpu = gpuTiming("playback/" + spec.name, frameMs, gpuOptions);
        // Per-step medians over every timed frame.
        auto stepMedian = [&](double PlayerStepTimes::*member) {
            std::vector<double> v;
            for (const PlayerStepTimes& s : steps) v.push_back(s.*member);
            if (v.empty()) return 0.0;
            std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
            return v[v.size() / 2];
        };
        // Throughput with frames in flight (wall clock, submit without waiting).
        const int wallFrames = env.quick ? 10 : 40;
        const Stopwatch wall;
        for (int k = 0; k < wallFrames; ++k) (void)player.submit(frameTime + 1e-3 * k);
        player.waitIdle();
        const double wallSeconds = wall.seconds();

        // The copy shader moving the same bytes (half read, half written).
        const auto copyBytes = static_cast<vk::DeviceSize>(player.bytesPerFrame() / 2.0) / 16 * 16;
        const DeviceBuffer source(context, copyBytes), destination(context, copyBytes);
        source.fill(0x3f800000u);
        StreamCopyKernel copy(context, source, destination, copyBytes);
        (void)copy.run();
        const Timing copyGpu = gpuTiming(
            "stream-copy/" + spec.name, [&] { return copy.run(); }, gpuOptions);

        // CPU reference frame (all cores).
        const PlaybackCurves sorted = sortCurvesByAu(curves, rig.auCount());
        const Timing cpu = measure(
            "cpu-reference/" + spec.name,
            [&](benchmark::State& state) {
                for (auto _ : state) {
                    benchmark::DoNotOptimize(
                        referenceFrame(rig, shapeWeightsFromAus(rig, auWeightsFromCurves(sorted, frameTime))));
                }
            },
            MeasureOptions{.repetitions = env.quick ? 1 : 3, .minTimeSeconds = 0.0, .fixedIterations = 2});

        const double bandwidth = player.bytesPerFrame() / gpu.median;
        const double copyBandwidth = copy.bytesMoved() / copyGpu.median;
        add(spec.name, "gpu_ms", gpu.median * 1e3, "ms");
        add(spec.name, "fps", 1.0 / gpu.median, "1/s");
        add(spec.name, "blend_ms", stepMedian(&PlayerStepTimes::blend), "ms");
        add(spec.name, "normals_ms", stepMedian(&PlayerStepTimes::normals), "ms");
        add(spec.name, "map_ms", stepMedian(&PlayerStepTimes::map), "ms");
        add(spec.name, "wall_fps_in_flight", wallFrames / wallSeconds, "1/s");
        add(spec.name, "bytes_per_frame", player.bytesPerFrame() / 1e6, "MB");
        if (spec.format == PlayerVertexFormat::PositionNormalCompact) {
            // The quantisation step of the compact positions (compact_vertex.hpp), in the template's units (cm).
            const PositionBox& box = player.asset()->positionBox();
            add(spec.name, "position_step", std::max({box.step(0), box.step(1), box.step(2)}), "template units");
        }
        add(spec.name, "bandwidth", bandwidth / 1e9, "GB/s");
        add(spec.name, "bandwidth_fraction", bandwidth / memcpyBytesPerSecond, "1");
        add(spec.name, "stream_fraction", bandwidth / copyBandwidth, "1");
        add(spec.name, "stream_copy_gpu_ms", copyGpu.median * 1e3, "ms");
        add(spec.name, "cpu_reference_ms", cpu.median * 1e3, "ms");
        add(spec.name, "speedup_vs_cpu", cpu.median / gpu.median, "1");

        // The dense morph-target peer: the same vertices, every AU stored per vertex (positions and normals).
        const auto denseAus = static_cast<std::uint32_t>(aus.size());
        const double denseRigBytes = 24.0 * spec.vertices * (denseAus + 1.0);
        add(spec.name, "rig_size_ratio", denseRigBytes / static_cast<double>(rig.bytes()), "1");
        try {
            DenseMorphBlend dense(context, static_cast<std::uint32_t>(spec.vertices), denseAus);
            // Values do not change the peer's time; they are the linearised mapping: each AU's template delta
            // interpolated at the point, its normal delta a tenth of it.
            dense.setData(
                [&](std::uint32_t first, std::uint32_t count, std::vector<float>& base, std::vector<float>& deltas) {
                    for (std::uint32_t i = 0; i < count; ++i) {
                        const std::uint32_t* r = rig.records.data() + std::size_t{kPlaybackRecordWords} * (first + i);
                        std::memcpy(&base[3 * i], r + 3, 12);
                        base[3 * (count + i) + 2] = 1.0f;
                        const std::uint32_t* t = rig.triangles.data() + 3 * (r[0] & 0xFFFFFu);
                        for (std::uint32_t k = 0; k < denseAus; ++k) {
                            const float* d = rig.displacements.data() + std::size_t{k} * 3 * rig.templateVertices;
                            for (int c = 0; c < 3; ++c) {
                                const float v = (d[3 * t[0] + c] + d[3 * t[1] + c] + d[3 * t[2] + c]) / 3.0f;
                                deltas[std::size_t{6} * count * k + 3 * i + c] = v;
                                deltas[std::size_t{6} * count * k + 3 * (count + i) + c] = 0.1f * v;
                            }
                        }
                    }
                });
            const std::vector<float> weights(denseAus, 0.5f);
            (void)dense.run(weights);
            const Timing denseGpu = gpuTiming(
                "dense-morph/" + spec.name, [&] { return dense.run(weights); }, gpuOptions);
            add(spec.name, "dense_morph_gpu_ms", denseGpu.median * 1e3, "ms");
            add(spec.name, "speedup_vs_dense_morph", denseGpu.median / gpu.median, "1");
        } catch (const Error& e) {
            std::fprintf(stderr, "playback %s: dense morph peer skipped: %s\n", spec.name.c_str(), e.what());
        }
    }
}

} // namespace facsmap::cli
