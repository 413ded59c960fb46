// facsmap bench blend: GPU time of x = v + sum_k w_k D_k (BlendKernel) at 100k and 1M vertices x 35 sets, the
// bytes it moves per frame and per second, against memcpy and against a plain vec4 copy shader (StreamCopyKernel)
// measured in the same run: on lavapipe the copy shader, not memcpy, is what a memory-bound kernel can reach.

#include "bench_registry.hpp"

#include "facsmap/baselines/blend.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/baselines/stream_copy.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace facsmap::cli {
namespace {

// Deterministic values in [-scale, scale) without the cost of a distribution over 10^8 numbers.
std::vector<float> hashedValues(std::size_t count, uint32_t seed, float scale) {
    std::vector<float> values(count);
    uint32_t state = seed * 2654435761u + 1u;
    for (float& v : values) {
        state = state * 1664525u + 1013904223u;
        v = scale * (static_cast<float>(state >> 8) / static_cast<float>(1u << 23) - 1.0f);
    }
    return values;
}

// GPU milliseconds (median over repetitions of the per-frame timestamp interval) of `runOnce`.
template <class Run> Timing measureGpu(const std::string& name, Run&& runOnce, const MeasureOptions& options) {
    return measure(
        name,
        [&](benchmark::State& state) {
            for (auto _ : state) {
                state.SetIterationTime(runOnce() * 1e-3);
            }
        },
        options);
}

struct BlendCaseSpec {
    std::string name;
    uint32_t vertices;
    uint32_t sets;
};

} // namespace

void benchBlend(BenchEnv& env) {
    const Context context;
    const std::string device = context.deviceName();
    MeasureOptions gpuOptions;
    gpuOptions.manualTime = true;
    gpuOptions.repetitions = env.quick ? 3 : 10;
    gpuOptions.minTimeSeconds = env.quick ? 0.05 : 0.3;
    MeasureOptions wallOptions;
    wallOptions.repetitions = env.quick ? 2 : 5;
    wallOptions.minTimeSeconds = env.quick ? 0.05 : 0.2;

    const double memcpyBytesPerSecond = memcpyBandwidth();
    env.report.add({"blend", "memcpy", "bandwidth", memcpyBytesPerSecond / 1e9, "GB/s", "cpu"});

    const std::vector<BlendCaseSpec> cases = {{"100k-x35", 100'000, 35}, {"1M-x35", 1'000'000, 35}};
    for (const BlendCaseSpec& spec : cases) {
        BlendKernel blend(context, spec.vertices, spec.sets);
        blend.setBase(hashedValues(std::size_t{3} * spec.vertices, 1, 1.0f));
        blend.setDisplacements(hashedValues(std::size_t{3} * spec.vertices * spec.sets, 2, 0.1f));
        const std::vector<float> weights = hashedValues(spec.sets, 3, 1.0f);
        (void)blend.run(weights); // the first dispatch compiles the shader (lavapipe): not a frame

        const Timing gpu = measureGpu(
            "blend/" + spec.name, [&] { return blend.run(weights); }, gpuOptions);
        const Timing wall = measure(
            "blend-wall/" + spec.name,
            [&](benchmark::State& state) {
                for (auto _ : state) {
                    benchmark::DoNotOptimize(blend.run(weights));
                }
            },
            wallOptions);

        // The copy shader moves as many bytes per run as one blend frame does (read + write).
        const vk::DeviceSize copyBytes = static_cast<vk::DeviceSize>(blend.bytesPerBlend() / 2.0) / 16 * 16;
        const DeviceBuffer source(context, copyBytes);
        const DeviceBuffer destination(context, copyBytes);
        source.fill(0x3f800000u);
        StreamCopyKernel copy(context, source, destination, copyBytes);
        (void)copy.run();
        const Timing copyGpu = measureGpu(
            "stream-copy/" + spec.name, [&] { return copy.run(); }, gpuOptions);

        const double blendBandwidth = blend.bytesPerBlend() / gpu.median;
        const double copyBandwidth = copy.bytesMoved() / copyGpu.median;
        auto add = [&](const std::string& caseName, const std::string& metric, double value, const std::string& unit) {
            env.report.add({"blend", caseName, metric, value, unit, device});
        };
        add(spec.name, "gpu_ms", gpu.median * 1e3, "ms");
        add(spec.name, "gpu_ms_min", gpu.min * 1e3, "ms");
        add(spec.name, "wall_ms", wall.median * 1e3, "ms");
        add(spec.name, "bytes_per_frame", blend.bytesPerBlend() / 1e6, "MB");
        add(spec.name, "bandwidth", blendBandwidth / 1e9, "GB/s");
        add(spec.name, "bandwidth_fraction_vs_memcpy", blendBandwidth / memcpyBytesPerSecond, "1");
        add(spec.name, "bandwidth_fraction_vs_stream_copy", blendBandwidth / copyBandwidth, "1");
        add(spec.name, "chunks", blend.chunkCount(), "1");
        const std::string copyCase = "stream-copy-" + spec.name;
        add(copyCase, "gpu_ms", copyGpu.median * 1e3, "ms");
        add(copyCase, "bandwidth", copyBandwidth / 1e9, "GB/s");
        add(copyCase, "bandwidth_fraction_vs_memcpy", copyBandwidth / memcpyBytesPerSecond, "1");
    }
}

} // namespace facsmap::cli
