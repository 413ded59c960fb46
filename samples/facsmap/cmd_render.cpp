// facsmap render RIG --recipe NAME|FILE --out DIR [--size 1024x1024] [--view front|three-quarter|profile|turntable]
//                [--fps 30] [--background R,G,B] [--mp4] [--peak | --at SECONDS] [--landmarks FILE]
// facsmap render RIG --contact-sheet [--recipe A,B,...] --out DIR [--size 256x256] [--columns N]
// facsmap render RIG --weights NAME=W[,NAME=W...] --out DIR: one frame with these AU or source-shape weights
//                (Player::setWeights, as a face tracker drives a host renderer), no recipe.
//
// Headless rendering: the Player (facsmap/playback/player.hpp) writes each frame into its own device buffer and the
// OffscreenRenderer (facsmap/render/offscreen_renderer.hpp) draws straight from that buffer, waiting on a semaphore the
// player's submit signals, so no vertex ever crosses to the CPU. Only the pixels come back; they go to an
// AsyncPngWriter, whose worker threads run zlib while the next frame renders. Frames are DIR/frame_00000.png ...
// Renders are pipelined: frame k is drawn while the pixels of frame k-1 are copied out.
// --mp4 turns the frames into DIR/<recipe>.mp4 with ffmpeg (must be on PATH; checked before rendering), written
// under a temporary name and renamed when ffmpeg succeeded.
// --contact-sheet: every AU of the rig at peak (weight 1) in a grid labelled with the AU names, after a neutral
// tile; with --recipe A,B,... instead every listed recipe at its peak (the time its AU weights sum highest).

#include "commands.hpp"
#include "render_command.hpp"
#include "output_directory.hpp"
#include "terminal_progress.hpp"

#include "facsmap/render/camera.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/render/offscreen_renderer.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/imaging/async_png_writer.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/imaging/image_draw.hpp"
#include "facsmap/imaging/image_io.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <span>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

std::uint32_t parseUnsigned(std::string_view text, std::string_view what) {
    std::uint32_t value = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size()) {
        throw InvalidInput(std::string(what) + " '" + std::string(text) + "': expected a whole number");
    }
    return value;
}

std::pair<std::uint32_t, std::uint32_t> parseSize(const std::string& text) {
    const auto x = text.find('x');
    if (x == std::string::npos) {
        throw InvalidInput("--size " + text + ": expected WIDTHxHEIGHT, e.g. 1024x1024");
    }
    const std::uint32_t w = parseUnsigned(std::string_view(text).substr(0, x), "--size width");
    const std::uint32_t h = parseUnsigned(std::string_view(text).substr(x + 1), "--size height");
    if (w < 16 || h < 16 || w > 8192 || h > 8192) {
        throw InvalidInput("--size " + text + ": each side must be in 16..8192");
    }
    return {w, h};
}

Rasterizer parseRasterizer(const std::string& text) {
    if (text == "auto") return Rasterizer::Automatic;
    if (text == "graphics") return Rasterizer::Graphics;
    if (text == "compute") return Rasterizer::Compute;
    throw InvalidInput("--rasterizer " + text + ": expected auto, graphics or compute");
}

// The player's output format; compact frames are drawn by the compute rasteriser alone.
PlayerVertexFormat parseVertexFormat(const std::string& format, Rasterizer rasterizer) {
    if (format == "packed") return PlayerVertexFormat::PositionNormalPacked;
    if (format != "compact") throw InvalidInput("--vertex-format " + format + ": expected packed or compact");
    if (rasterizer == Rasterizer::Graphics) {
        throw InvalidInput("--vertex-format compact: drawn by the compute rasteriser only, not --rasterizer graphics");
    }
    return PlayerVertexFormat::PositionNormalCompact;
}

std::array<float, 3> parseBackground(const std::string& text) {
    std::array<float, 3> rgb{};
    std::size_t start = 0;
    for (int c = 0; c < 3; ++c) {
        const std::size_t comma = text.find(',', start);
        if ((c < 2) != (comma != std::string::npos)) {
            throw InvalidInput("--background " + text + ": expected R,G,B with values 0..255");
        }
        const std::uint32_t v = parseUnsigned(
            std::string_view(text).substr(start, c < 2 ? comma - start : std::string::npos), "--background");
        if (v > 255) {
            throw InvalidInput("--background " + text + ": values must be 0..255");
        }
        rgb[static_cast<std::size_t>(c)] = static_cast<float>(v) / 255.0f;
        start = comma + 1;
    }
    return rgb;
}

double luminanceOf(const std::array<float, 3>& rgb) { return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]; }

CameraView parseView(const std::string& view) {
    if (view == "front") {
        return CameraView::Front;
    }
    if (view == "three-quarter") {
        return CameraView::ThreeQuarter;
    }
    if (view == "profile") {
        return CameraView::Profile;
    }
    if (view == "turntable") {
        return CameraView::Turntable;
    }
    throw InvalidInput("--view " + view + ": expected front, three-quarter, profile or turntable");
}

std::vector<std::string> splitList(const std::string& text) {
    std::vector<std::string> items;
    std::stringstream in(text);
    std::string item;
    while (std::getline(in, item, ',')) {
        if (!item.empty()) {
            items.push_back(item);
        }
    }
    return items;
}

// The first PATH entry holding an executable `name`; empty when there is none.
fs::path findOnPath(const std::string& name) {
    const char* path = std::getenv("PATH");
    if (path == nullptr) {
        return {};
    }
    std::stringstream in(path);
    std::string dir;
    while (std::getline(in, dir, ':')) {
        const fs::path candidate = fs::path(dir.empty() ? "." : dir) / name;
        if (::access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) {
            return candidate;
        }
    }
    return {};
}

// Runs a program without a shell (paths with spaces or quotes need no escaping); returns its exit status.
int runProgram(const fs::path& program, const std::vector<std::string>& args) {
    std::vector<char*> argv;
    std::vector<std::string> storage = args;
    storage.insert(storage.begin(), program.string());
    for (std::string& s : storage) {
        argv.push_back(s.data());
    }
    argv.push_back(nullptr);
    pid_t pid = 0;
    if (::posix_spawn(&pid, program.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
        return -1;
    }
    int status = 0;
    if (::waitpid(pid, &status, 0) < 0) {
        return -1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void encodeMp4(const fs::path& ffmpeg, const fs::path& dir, double fps, const fs::path& file) {
    std::random_device entropy;
    fs::path temp = file;
    temp.replace_extension(".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(entropy()) + ".mp4");
    char rate[32];
    std::snprintf(rate, sizeof rate, "%.6g", fps);
    // yuv420p with even sides (the scale filter rounds down) is what players and browsers accept.
    const int status =
        runProgram(ffmpeg, {"-hide_banner", "-loglevel", "error", "-y", "-framerate", rate, "-i",
                            (dir / "frame_%05d.png").string(), "-vf", "scale=trunc(iw/2)*2:trunc(ih/2)*2", "-c:v",
                            "libx264", "-pix_fmt", "yuv420p", temp.string()});
    std::error_code ignored;
    if (status != 0) {
        fs::remove(temp, ignored);
        throw IoError(file, "ffmpeg failed (exit status " + std::to_string(status) + "); the PNG frames are kept");
    }
    std::error_code error;
    fs::rename(temp, file, error);
    if (error) {
        fs::remove(temp, ignored);
        throw IoError(file, "cannot rename the encoded video into place: " + error.message());
    }
}

// "jawOpen=0.8,mouthSmile_L=0.4" as named weights. @throws InvalidInput naming the item that is not NAME=NUMBER.
std::vector<NamedWeight> parseWeights(const std::string& list) {
    std::vector<NamedWeight> weights;
    for (const std::string& item : splitList(list)) {
        const std::size_t eq = item.find('=');
        std::size_t used = 0;
        float value = 0.0f;
        bool ok = eq != std::string::npos && eq > 0 && eq + 1 < item.size();
        if (ok) {
            try {
                value = std::stof(item.substr(eq + 1), &used);
            } catch (const std::exception&) {
                ok = false;
            }
            ok = ok && used == item.size() - eq - 1 && std::isfinite(value);
        }
        if (!ok) {
            throw InvalidInput("--weights: '" + item + "' is not NAME=WEIGHT (e.g. jawOpen=0.8)");
        }
        weights.push_back({item.substr(0, eq), value});
    }
    if (weights.empty()) {
        throw InvalidInput("--weights: no NAME=WEIGHT given");
    }
    return weights;
}

// The time in [0, duration] at which the recipe's AU weights sum highest (earliest such time): "at peak".
double peakTime(const Recipe& recipe, std::span<const std::string> auOrder) {
    const double duration = recipe.duration();
    double best = 0.0;
    double bestSum = -1.0;
    constexpr int kSamples = 400;
    for (int i = 0; i <= kSamples; ++i) {
        const double t = duration * i / kSamples;
        const std::vector<float> w = auWeightsAt(recipe, auOrder, t);
        double sum = 0.0;
        for (float x : w) {
            sum += x;
        }
        if (sum > bestSum + 1e-9) {
            bestSum = sum;
            best = t;
        }
    }
    return best;
}

// A recipe holding one AU at weight 1 from 0.5 s to 1.5 s.
Recipe singleAuRecipe(const std::string& au) {
    Recipe r;
    r.name = au;
    AuEvent e;
    e.au = au;
    e.params.onsetLatency = 0.0;
    e.params.peakLatency = 0.5;
    e.params.peakAmplitude = 1.0;
    e.params.sustainment = 1.0;
    e.params.offsetLatency = 2.0;
    r.events.push_back(e);
    return r;
}

struct Scene {
    Context context;
    Rig rig;
    std::unique_ptr<Player> player;
    std::unique_ptr<OffscreenRenderer> renderer;
};

// `weights` (render --weights) are checked against the rig as it is read: a bad name is refused before any
// progress line.
std::unique_ptr<Scene> makeScene(const RenderArgs& args, std::uint32_t width, std::uint32_t height,
                                 TerminalProgress& progress, std::span<const NamedWeight> weights = {}) {
    auto scene = std::make_unique<Scene>();
    progress.stage("load rig " + args.rig);
    scene->rig = readRig(args.rig);
    if (!weights.empty()) {
        try {
            (void)resolveNamedWeights(actionUnitNames(scene->rig), scene->rig.shapeNames, weights);
        } catch (const InvalidInput& e) {
            throw InvalidInput(args.rig + ": --weights: " + e.what());
        }
    }
    progress.done();
    progress.stage("set up GPU playback and renderer on " + scene->context.deviceName());
    PlayerOptions playerOptions;
    playerOptions.framesInFlight = 2;
    const Rasterizer rasterizer = parseRasterizer(args.rasterizer);
    playerOptions.format = parseVertexFormat(args.vertexFormat, rasterizer);
    playerOptions.readback = false; // the renderer reads the player's output buffer on the device
    scene->player = std::make_unique<Player>(scene->context, buildPlaybackRig(scene->rig), playerOptions);
    RendererOptions rendererOptions;
    rendererOptions.width = width;
    rendererOptions.height = height;
    rendererOptions.samples = args.samples;
    rendererOptions.framesInFlight = 2;
    rendererOptions.background = parseBackground(args.background);
    rendererOptions.rasterizer = rasterizer;
    if (playerOptions.format == PlayerVertexFormat::PositionNormalCompact) {
        rendererOptions.compactBox = scene->player->asset()->positionBox();
    }
    scene->renderer = std::make_unique<OffscreenRenderer>(scene->context, scene->rig, rendererOptions);
    progress.done();
    return scene;
}

// The renderer's face frame is the box of every target vertex the rig moves, which on a bust or a body reaches
// down to the shoulders. "face" framing keeps its axes but boxes only the conformed template vertices (Rig::
// templateNeutral) that some AU moves by more than 5% of the largest AU displacement: brows to chin, so the
// expression fills the image; "target" keeps the renderer's box.
Camera frameView(const OffscreenRenderer& renderer, const Rig& rig, const std::string& framing,
                 const CameraOptions& options) {
    if (framing == "target" || rig.templateNeutral.rows() == 0) {
        if (framing != "target" && framing != "face") {
            throw InvalidInput("--framing " + framing + ": expected face or target");
        }
        return renderer.camera(options);
    }
    if (framing != "face") {
        throw InvalidInput("--framing " + framing + ": expected face or target");
    }
    FaceFrame frame = renderer.faceFrame();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    const Eigen::Index n = rig.templateNeutral.rows();
    Eigen::VectorXd motion = Eigen::VectorXd::Zero(n);
    for (const Positions& d : rig.shapeDisplacements) {
        if (d.rows() == n) {
            motion = motion.cwiseMax(d.rowwise().norm());
        }
    }
    const double threshold = 0.05 * motion.maxCoeff();
    for (Eigen::Index i = 0; i < n; ++i) {
        if (!(motion[i] > threshold) && threshold > 0.0) {
            continue;
        }
        const Eigen::Vector3d p = rig.templateNeutral.row(i).transpose();
        const Eigen::Vector3d local(p.dot(frame.right), p.dot(frame.up), p.dot(frame.forward));
        lo = lo.cwiseMin(local);
        hi = hi.cwiseMax(local);
    }
    const Eigen::Vector3d mid = 0.5 * (lo + hi);
    frame.center = mid.x() * frame.right + mid.y() * frame.up + mid.z() * frame.forward;
    frame.halfExtents = 0.5 * (hi - lo);
    return frameCamera(frame, options, static_cast<double>(renderer.width()) / renderer.height());
}

// Draws the landmarks (rest positions) as dots with a dark ring, for checking a landmark file by eye.
void markLandmarks(Image& image, const Landmarks& landmarks, const Rig& rig, const Camera& camera) {
    const auto radius = static_cast<std::int64_t>(std::max<std::uint32_t>(2, image.width() / 160));
    for (const auto& [name, lm] : landmarks.byName) {
        const Eigen::Vector3d p = landmarks.positionOf(name, rig.target);
        const auto pixel = camera.project(p, image.width(), image.height());
        if (!pixel) {
            continue;
        }
        const auto cx = static_cast<std::int64_t>(std::floor(pixel->x()));
        const auto cy = static_cast<std::int64_t>(std::floor(pixel->y()));
        for (std::int64_t dy = -radius - 1; dy <= radius + 1; ++dy) {
            for (std::int64_t dx = -radius - 1; dx <= radius + 1; ++dx) {
                const std::int64_t r2 = dx * dx + dy * dy;
                if (r2 <= radius * radius) {
                    image.set(cx + dx, cy + dy, Rgba8{255, 40, 40, 255});
                } else if (r2 <= (radius + 1) * (radius + 1)) {
                    image.set(cx + dx, cy + dy, Rgba8{0, 0, 0, 255});
                }
            }
        }
    }
}

} // namespace

void renderAnimation(const RenderArgs& args) {
    const auto [width, height] =
        args.size.empty() ? std::pair<std::uint32_t, std::uint32_t>{1024, 1024} : parseSize(args.size);
    if (!(args.fps > 0.0 && args.fps <= 1000.0)) {
        throw InvalidInput("--fps " + std::to_string(args.fps) + ": expected a rate in (0, 1000]");
    }
    (void)parseBackground(args.background); // refuse bad options before the rig loads
    // Frames (and the video) are staged beside --out and moved in once all are written: a render that fails half
    // way leaves --out as it was, not with the first half of a clip. Made first: it also takes --out's lock, so a
    // second render into the same --out is refused before it loads anything.
    StagedOutput staged(args.out);
    CameraOptions cameraOptions;
    cameraOptions.view = parseView(args.view);
    const bool turntable = cameraOptions.view == CameraView::Turntable;
    fs::path ffmpeg;
    if (args.mp4) {
        ffmpeg = findOnPath("ffmpeg");
        if (ffmpeg.empty()) {
            throw InvalidInput("--mp4: ffmpeg is not on PATH (install ffmpeg, or leave out --mp4 for PNG frames)");
        }
    }
    // A still frame of a tracker's weights, or a recipe's frames.
    const bool byWeights = !args.weights.empty();
    const std::vector<NamedWeight> weights = byWeights ? parseWeights(args.weights) : std::vector<NamedWeight>{};
    const Recipe recipe = byWeights ? Recipe{} : loadRecipe(args.recipe);
    const std::string label = byWeights ? std::string("weights") : recipe.name;
    std::optional<Landmarks> landmarks;
    if (!args.landmarks.empty()) {
        landmarks = readLandmarks(args.landmarks);
    }
    TerminalProgress progress;
    const std::unique_ptr<Scene> scene = makeScene(args, width, height, progress, weights);
    if (landmarks) {
        checkLandmarks(*landmarks, scene->rig.target, args.landmarks);
    }
    if (byWeights) {
        scene->player->setWeights(weights); // the names were checked against the rig as it was read
    } else {
        checkAgainst(recipe, scene->player->auNames());
        scene->player->setRecipe(recipe);
    }
    OffscreenRenderer& renderer = *scene->renderer;
    Player& player = *scene->player;

    std::vector<double> times;
    if (byWeights) {
        times.push_back(0.0); // the weights hold whatever the time
    } else if (args.peak) {
        times.push_back(peakTime(recipe, player.auNames()));
    } else if (args.at >= 0.0) {
        times.push_back(args.at);
    } else {
        const auto frames = static_cast<std::size_t>(std::floor(recipe.duration() * args.fps)) + 1;
        for (std::size_t k = 0; k < frames; ++k) {
            times.push_back(static_cast<double>(k) / args.fps);
        }
    }
    const fs::path& out = staged.path();
    const std::size_t workers = std::clamp<std::size_t>(std::thread::hardware_concurrency() / 2, 1, 4);
    AsyncPngWriter writer(2 * workers + 2, workers);
    progress.stage("render '" + label + "' (" + std::to_string(times.size()) + " frames, " + std::to_string(width) +
                   "x" + std::to_string(height) + ", " + std::to_string(renderer.samples()) + "x MSAA) on " +
                   scene->context.deviceName());
    std::vector<double> drawMs;
    std::vector<Camera> cameras;
    auto collect = [&](const RenderTicket& ticket, std::size_t k) {
        Image image(width, height, renderer.pixels(ticket));
        drawMs.push_back(renderer.milliseconds(ticket).draw);
        if (landmarks) {
            markLandmarks(image, *landmarks, scene->rig, cameras[k]);
        }
        char name[32];
        std::snprintf(name, sizeof name, "frame_%05zu.png", k);
        writer.write(out / name, std::move(image));
        progress.update(static_cast<double>(k + 1) / static_cast<double>(times.size()), name);
    };
    RenderTicket previous;
    for (std::size_t k = 0; k < times.size(); ++k) {
        if (turntable) {
            cameraOptions.turntableDegrees =
                times.size() > 1 ? args.turntableDegrees * static_cast<double>(k) / static_cast<double>(times.size())
                                 : 0.0;
        }
        cameras.push_back(frameView(renderer, scene->rig, args.framing, cameraOptions));
        const vk::Semaphore ready = renderer.nextWaitSemaphore();
        const PlayerFrame frame = player.submit(times[k], ready);
        const RenderTicket ticket =
            renderer.render(player.output(frame.slot).handle(), 0, player.format(), cameras.back(), ready);
        if (k > 0) {
            collect(previous, k - 1); // frame k renders while k-1 is copied out and queued for zlib
        }
        previous = ticket;
    }
    collect(previous, times.size() - 1);
    writer.finish();
    progress.done();
    if (args.mp4) {
        progress.stage("encode mp4 with ffmpeg");
        encodeMp4(ffmpeg, out, args.fps, out / (label + ".mp4"));
        progress.done();
    }
    staged.commit();
    std::sort(drawMs.begin(), drawMs.end());
    if (args.quiet) {
        return;
    }
    std::cout << "wrote " << times.size() << " frames (" << width << "x" << height << ") to " << args.out << " ("
              << drawMs[drawMs.size() / 2] << " ms GPU draw per frame on " << scene->context.deviceName() << ")\n";
    if (args.mp4) {
        std::cout << "wrote " << (fs::path(args.out) / (label + ".mp4")).string() << "\n";
    }
}

void renderContactSheet(const RenderArgs& args) {
    const auto [width, height] =
        args.size.empty() ? std::pair<std::uint32_t, std::uint32_t>{256, 256} : parseSize(args.size);
    if (args.mp4 || args.peak || !args.weights.empty()) {
        throw InvalidInput("--contact-sheet takes no --mp4, --peak or --weights");
    }
    (void)parseBackground(args.background);
    checkOutputDirectory(args.out);
    CameraOptions cameraOptions;
    cameraOptions.view = parseView(args.view);
    if (cameraOptions.view == CameraView::Turntable) {
        throw InvalidInput("--contact-sheet: --view turntable needs an animation");
    }
    TerminalProgress progress;
    const std::unique_ptr<Scene> scene = makeScene(args, width, height, progress);
    Player& player = *scene->player;
    OffscreenRenderer& renderer = *scene->renderer;
    const Camera camera = frameView(renderer, scene->rig, args.framing, cameraOptions);

    // One (recipe, time, label) per tile.
    struct Tile {
        Recipe recipe;
        double time;
        std::string label;
    };
    std::vector<Tile> tiles;
    if (args.recipe.empty()) {
        if (player.auNames().empty()) {
            throw InvalidInput(args.rig + ": the rig has no AUs");
        }
        tiles.push_back({singleAuRecipe(player.auNames().front()), 0.0, "NEUTRAL"});
        for (const std::string& au : player.auNames()) {
            tiles.push_back({singleAuRecipe(au), 1.0, au});
        }
    } else {
        for (const std::string& name : splitList(args.recipe)) {
            Recipe r = loadRecipe(name);
            checkAgainst(r, player.auNames());
            const double t = peakTime(r, player.auNames());
            // Upper case: the bitmap font's few lower-case glyphs are for units (image_draw.hpp).
            std::string label = r.name;
            std::transform(label.begin(), label.end(), label.begin(),
                           [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
            tiles.push_back({r, t, label});
        }
        if (tiles.empty()) {
            throw InvalidInput("--recipe '" + args.recipe + "': no recipe named");
        }
    }
    progress.stage("render " + std::to_string(tiles.size()) + " tiles on " + scene->context.deviceName());
    std::vector<Image> images;
    std::vector<std::string> labels;
    for (std::size_t k = 0; k < tiles.size(); ++k) {
        player.setRecipe(tiles[k].recipe);
        const vk::Semaphore ready = renderer.nextWaitSemaphore();
        const PlayerFrame frame = player.submit(tiles[k].time, ready);
        const RenderTicket ticket =
            renderer.render(player.output(frame.slot).handle(), 0, player.format(), camera, ready);
        images.emplace_back(width, height, renderer.pixels(ticket));
        labels.push_back(tiles[k].label);
        progress.update(static_cast<double>(k + 1) / static_cast<double>(tiles.size()), tiles[k].label);
    }
    progress.done();
    ContactSheetOptions sheetOptions;
    const std::array<float, 3> bg = parseBackground(args.background);
    sheetOptions.background = Rgba8{static_cast<std::uint8_t>(std::lround(bg[0] * 255.0f)),
                                    static_cast<std::uint8_t>(std::lround(bg[1] * 255.0f)),
                                    static_cast<std::uint8_t>(std::lround(bg[2] * 255.0f)), 255};
    sheetOptions.labelColour = luminanceOf(bg) > 0.5 ? Rgba8{20, 20, 20, 255} : Rgba8{235, 235, 235, 255};
    sheetOptions.labelScale = width >= 192 ? 2 : 1;
    sheetOptions.columns =
        args.columns != 0 ? args.columns : static_cast<std::uint32_t>(std::ceil(std::sqrt(images.size())));
    const Image sheet = contactSheet(images, labels, sheetOptions);
    const fs::path out(args.out);
    fs::create_directories(out);
    writePng(out / "contact_sheet.png", sheet);
    if (args.quiet) {
        return;
    }
    std::cout << "wrote " << (out / "contact_sheet.png").string() << " (" << images.size() << " tiles of " << width
              << "x" << height << ", " << sheet.width() << "x" << sheet.height() << ")\n";
}

std::string ffmpegOnPath() { return findOnPath("ffmpeg").string(); }

void addRenderCommand(CLI::App& app) {
    auto args = std::make_shared<RenderArgs>();
    CLI::App* cmd = app.add_subcommand("render", "render a recipe on a rig headless (GPU) into PNG frames or a "
                                                 "contact sheet of every AU");
    cmd->add_option("rig", args->rig, "rig file (.facsrig)")->required();
    cmd->add_option("--recipe", args->recipe,
                    "built-in recipe name or recipe JSON file (with --contact-sheet: a comma-separated list)");
    cmd->add_option("--out", args->out, "output directory")->required();
    cmd->add_option("--size", args->size, "WIDTHxHEIGHT (default 1024x1024; 256x256 a tile with --contact-sheet)");
    cmd->add_option("--view", args->view, "front, three-quarter, profile or turntable")->capture_default_str();
    cmd->add_option("--turntable-degrees", args->turntableDegrees, "degrees turned over the clip (turntable view)")
        ->capture_default_str();
    cmd->add_option("--fps", args->fps, "frames per second")->capture_default_str();
    cmd->add_option("--background", args->background, "background colour R,G,B (0..255, sRGB)")->capture_default_str();
    cmd->add_option("--samples", args->samples, "MSAA samples (lowered to what the device supports)")
        ->capture_default_str();
    cmd->add_flag("--mp4", args->mp4, "also encode DIR/<recipe>.mp4 with ffmpeg (must be on PATH)");
    cmd->add_flag("--peak", args->peak, "render one frame, at the recipe's peak");
    cmd->add_option("--weights", args->weights,
                    "NAME=W[,NAME=W...]: one frame with these AU weights (AU12=1) or source-shape weights "
                    "(jawOpen=0.8,mouthSmile_L=0.4; see export --morphs shapes for the names), instead of a recipe");
    cmd->add_option("--at", args->at, "render one frame, at this time in seconds (0: the neutral)");
    cmd->add_option("--landmarks", args->landmarks, "mark these landmarks (JSON of the target) in every frame");
    cmd->add_flag("--contact-sheet", args->contactSheet,
                  "one image DIR/contact_sheet.png: every AU at peak (or every --recipe at its peak), labelled");
    cmd->add_option("--framing", args->framing,
                    "face: frame the transferred face (the conformed template); target: every vertex the rig moves")
        ->capture_default_str();
    cmd->add_option("--rasterizer", args->rasterizer,
                    "auto (compute for dense targets where the device has 64-bit atomics), graphics (the graphics "
                    "pipeline, MSAA) or compute (the compute rasteriser)")
        ->capture_default_str();
    cmd->add_option("--vertex-format", args->vertexFormat,
                    "packed (16 bytes a vertex) or compact (8 bytes: 16-bit positions and normals, drawn by the "
                    "compute rasteriser)")
        ->capture_default_str();
    cmd->add_option("--columns", args->columns, "tiles per row of the contact sheet (default: a square grid)");
    cmd->callback([args] {
        // Both refused before the rig is read.
        (void)parseVertexFormat(args->vertexFormat, parseRasterizer(args->rasterizer));
        if (args->contactSheet) {
            renderContactSheet(*args);
        } else {
            if (!args->weights.empty() && (!args->recipe.empty() || args->peak || args->at >= 0.0 || args->mp4)) {
                throw InvalidInput("render: --weights is one still frame; it takes no --recipe, --peak, --at or --mp4");
            }
            if (args->recipe.empty() && args->weights.empty()) {
                throw InvalidInput("render: give --recipe NAME|FILE or --weights NAME=W,... (or --contact-sheet)");
            }
            renderAnimation(*args);
        }
    });
}

} // namespace facsmap::cli
