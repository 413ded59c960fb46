// facsmap bench render: the OffscreenRenderer (facsmap/render/offscreen_renderer.hpp) drawing Player frames of a dense
// target straight from the player's output buffer, 1024 x 1024, readback included (PNG writing is not). Targets
// (bench_dense_target.hpp: the ICT skin template with 35 AUs when the data is there, else the synthetic face): points
// sampled on it, the template subdivided to a 1M-vertex mesh, and the template itself; each drawn as Automatic picks
// (the compute rasteriser for the dense ones) and, in a case of its own, by the other rasteriser (the graphics
// pipeline with 4x MSAA, or compute), so both are measured in one run. Frames are pipelined as an application would
// run them: frame i+1 is played and drawn while the CPU copies frame i's pixels out. Reported: wall-clock fps of that
// loop and the GPU milliseconds (timestamps, medians) of playback, draw (render pass with the MSAA resolve, or the
// compute passes) and readback (the copy; none in compute, whose resolve writes the readback buffer). The "-compact"
// cases play and draw 8-byte PositionNormalCompact frames (the compute rasteriser decodes them).

#include "bench_dense_target.hpp"
#include "bench_registry.hpp"

#include "facsmap/core/stopwatch.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/imaging/image_io.hpp"
#include "facsmap/render/offscreen_renderer.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facsmap::cli {
void benchRender(BenchEnv& env) {
    const Context context;
    const std::string device = context.deviceName();
    auto add = [&](const std::string& caseName, const std::string& metric, double value, const std::string& unit) {
        env.report.add({"render", caseName, metric, value, unit, device});
    };
    const BenchTemplate templ = loadBenchTemplate(env);
    const std::vector<PackedCurve> curves = allActiveBenchCurves(templ.shapeNames.size());
    std::fprintf(stderr, "render: template %s, %lld vertices, %zu AUs\n", templ.name.c_str(),
                 static_cast<long long>(templ.mesh.positions.rows()), templ.shapeNames.size());

    struct Spec {
        std::string name;
        std::size_t vertices;
        std::uint32_t size;
        bool mesh; ///< the template subdivided (triangles), else points sampled on it (splats)
        Rasterizer rasterizer = Rasterizer::Automatic;
        PlayerVertexFormat format = PlayerVertexFormat::PositionNormalPacked; ///< "-compact": 8-byte frames
    };
    // The Automatic cases draw as a user's render does; the "-graphics" and "-compute" ones force a rasteriser, so
    // both are measured on the same target in the same run.
    std::vector<Spec> specs = {{"dense-1M-1024", 1'000'000, 1024, false}, {"mesh-1M-1024", 1'000'000, 1024, true}};
    if (!env.quick) {
        specs = {{"dense-100k-1024", 100'000, 1024, false},
                 {"dense-100k-1024-graphics", 100'000, 1024, false, Rasterizer::Graphics},
                 {"dense-1M-1024", 1'000'000, 1024, false},
                 {"dense-1M-1024-graphics", 1'000'000, 1024, false, Rasterizer::Graphics},
                 {"dense-1M-1024-compact", 1'000'000, 1024, false, Rasterizer::Automatic,
                  PlayerVertexFormat::PositionNormalCompact},
                 {"mesh-1M-1024", 1'000'000, 1024, true},
                 {"mesh-1M-1024-compact", 1'000'000, 1024, true, Rasterizer::Automatic,
                  PlayerVertexFormat::PositionNormalCompact},
                 {"mesh-1M-1024-graphics", 1'000'000, 1024, true, Rasterizer::Graphics},
                 {"mesh-ict-1024", 0, 1024, true},
                 {"mesh-ict-1024-compute", 0, 1024, true, Rasterizer::Compute}};
    }
    for (const Spec& spec : specs) {
        if (!caseSelected("FACSMAP_RENDER_CASES", spec.name)) continue;
        // vertices 0: the template itself as the target mesh (its own resolution, ~11k vertices for ICT).
        const Rig rig = spec.mesh ? meshBenchRig(templ, spec.vertices) : denseBenchRig(templ, spec.vertices);
        const PlaybackRig playback = buildPlaybackRig(rig);
        PlayerOptions playerOptions;
        playerOptions.format = spec.format;
        Player player(context, playback, playerOptions);
        player.setCurves(curves);
        RendererOptions options;
        options.width = spec.size;
        options.height = spec.size;
        options.rasterizer = spec.rasterizer;
        if (spec.format == PlayerVertexFormat::PositionNormalCompact) {
            options.compactBox = player.asset()->positionBox();
        }
        OffscreenRenderer renderer(context, rig, options);
        const Camera camera = renderer.camera(CameraOptions{CameraView::ThreeQuarter});
        std::vector<std::uint8_t> image(std::size_t{4} * spec.size * spec.size);

        std::vector<double> playMs, drawMs, readMs;
        // One pipelined step: play and draw frame k, then copy out frame k-1 (its render has had a frame's time).
        std::optional<std::pair<PlayerFrame, RenderTicket>> previous;
        auto step = [&](double t, bool record) {
            const vk::Semaphore ready = renderer.nextWaitSemaphore();
            const PlayerFrame frame = player.submit(t, ready);
            const RenderTicket ticket =
                renderer.render(player.output(frame.slot).handle(), 0, player.format(), camera, ready);
            if (previous) {
                const std::span<const std::uint8_t> pixels = renderer.pixels(previous->second);
                std::memcpy(image.data(), pixels.data(), pixels.size());
                if (record) {
                    playMs.push_back(player.gpuMilliseconds(previous->first));
                    const RenderTimes times = renderer.milliseconds(previous->second);
                    drawMs.push_back(times.draw);
                    readMs.push_back(times.readback);
                }
            }
            previous = std::make_pair(frame, ticket);
        };
        auto drain = [&] {
            if (!previous) return;
            const std::span<const std::uint8_t> pixels = renderer.pixels(previous->second);
            std::memcpy(image.data(), pixels.data(), pixels.size());
            previous.reset();
        };
        // Warm-up: lavapipe compiles shaders at first use.
        for (int k = 0; k < 3; ++k) step(0.6, false);
        drain();
        const int frames = env.quick ? 8 : 40;
        const Stopwatch wall;
        for (int k = 0; k < frames; ++k) step(0.3 + 0.6 * k / frames, true);
        drain();
        const double seconds = wall.seconds();

        // FACSMAP_BENCH_RENDER_PNG=DIR: the last frame of each case as DIR/<case>.png, to look at what was timed.
        if (const char* dir = std::getenv("FACSMAP_BENCH_RENDER_PNG")) {
            writePng(std::filesystem::path(dir) / (spec.name + ".png"), Image(spec.size, spec.size, image));
        }
        add(spec.name, "fps", frames / seconds, "1/s");
        add(spec.name, "frame_ms", 1e3 * seconds / frames, "ms");
        add(spec.name, "playback_gpu_ms", median(playMs), "ms");
        add(spec.name, "draw_gpu_ms", median(drawMs), "ms");
        add(spec.name, "readback_gpu_ms", median(readMs), "ms");
        add(spec.name, "gpu_ms", median(playMs) + median(drawMs) + median(readMs), "ms");
        add(spec.name, "samples", renderer.samples(), "1");
        add(spec.name, "compute_rasterizer", renderer.rasterizer() == Rasterizer::Compute ? 1.0 : 0.0, "1");
        add(spec.name, "vertices", static_cast<double>(rig.target.vertexCount()), "1");
        add(spec.name, "triangles", static_cast<double>(rig.target.faces.size()), "1");
    }
}

} // namespace facsmap::cli
