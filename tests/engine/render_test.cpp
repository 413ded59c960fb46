// OffscreenRenderer: a synthetic face rig drawn straight from Player outputs. Coverage and centring of the face,
// neutral vs smile differing at the mouth and not on the forehead (regions found by projecting template landmarks
// with the same camera), bit-identical renders, the semaphore and barrier paths agreeing, point clouds drawn as
// splats, the compute rasteriser against the graphics pipeline, bad input refused; an ICT identity rig framed and drawn when the shared data is there.

#include "vulkan_fixture.hpp"

#include "facsmap/render/offscreen_renderer.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/vulkan_error.hpp"
#include "facsmap/rig/facs_table.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>
#include <vector>

namespace facsmap {
namespace {

using test::VulkanTest;

constexpr std::uint32_t kSize = 256;

// Every vertex is the corner of one of its own triangles, offset 0, weight 1: the dense target is the template.
Rig identityRig(const Mesh& mesh, const std::vector<std::string>& names, const std::vector<Positions>& deltas) {
    Rig rig;
    rig.target = mesh;
    rig.templateNeutral = mesh.positions;
    rig.binding.templateTriangles = mesh.triangles();
    rig.binding.points.assign(mesh.vertexCount(), BoundPoint{});
    std::vector<bool> bound(mesh.vertexCount(), false);
    for (std::size_t t = 0; t < rig.binding.templateTriangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = rig.binding.templateTriangles[t][static_cast<std::size_t>(k)];
            if (!bound[v]) {
                bound[v] = true;
                rig.binding.points[v] =
                    BoundPoint{static_cast<std::uint32_t>(t), k == 1 ? 1.0f : 0.0f, k == 2 ? 1.0f : 0.0f, 0.0f, 1.0f};
            }
        }
    }
    rig.shapeNames = names;
    rig.shapeDisplacements = deltas;
    rig.actionUnits = ictFacsTable(rig.shapeNames);
    return rig;
}

struct Coverage {
    double fraction = 0.0;     ///< of pixels that are not the background
    double cx = 0.0, cy = 0.0; ///< their centroid, as fractions of the image size
};

// Whether the pixel whose red byte is rgba[i] differs from the background (the top-left corner is background in
// every view used here) by more than 3 levels summed over R, G, B.
bool isCovered(std::span<const std::uint8_t> rgba, std::size_t i) {
    return std::abs(rgba[i] - rgba[0]) + std::abs(rgba[i + 1] - rgba[1]) + std::abs(rgba[i + 2] - rgba[2]) > 3;
}

Coverage coverageOf(std::span<const std::uint8_t> rgba, std::uint32_t w, std::uint32_t h) {
    Coverage c;
    std::size_t count = 0;
    for (std::uint32_t y = 0; y < h; ++y) {
        for (std::uint32_t x = 0; x < w; ++x) {
            if (isCovered(rgba, 4 * (std::size_t{y} * w + x))) {
                ++count;
                c.cx += x + 0.5;
                c.cy += y + 0.5;
            }
        }
    }
    c.fraction = static_cast<double>(count) / (static_cast<double>(w) * h);
    if (count > 0) {
        c.cx /= static_cast<double>(count) * w;
        c.cy /= static_cast<double>(count) * h;
    }
    return c;
}

struct Box {
    int x0, y0, x1, y1; // inclusive-exclusive pixel box
};

Box boxAround(const std::vector<Eigen::Vector2d>& points, double grow, double minHalf, std::uint32_t size) {
    Eigen::Vector2d lo = points.front(), hi = points.front();
    for (const auto& p : points) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    const Eigen::Vector2d centre = 0.5 * (lo + hi);
    const Eigen::Vector2d half = (0.5 * (hi - lo) * (1.0 + grow)).cwiseMax(Eigen::Vector2d::Constant(minHalf));
    const auto clampi = [&](double v) {
        return std::clamp(static_cast<int>(std::lround(v)), 0, static_cast<int>(size));
    };
    return Box{clampi(centre.x() - half.x()), clampi(centre.y() - half.y()), clampi(centre.x() + half.x()),
               clampi(centre.y() + half.y())};
}

// Mean absolute difference per channel (RGB, 0..255) inside the box.
double meanDifference(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b, const Box& box,
                      std::uint32_t width) {
    double sum = 0.0;
    std::size_t n = 0;
    for (int y = box.y0; y < box.y1; ++y) {
        for (int x = box.x0; x < box.x1; ++x) {
            const std::size_t i = 4 * (static_cast<std::size_t>(y) * width + static_cast<std::size_t>(x));
            for (int c = 0; c < 3; ++c) {
                sum += std::abs(int{a[i + c]} - int{b[i + c]});
                ++n;
            }
        }
    }
    return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

double peakTimeOf(const Recipe& recipe, const std::vector<std::string>& aus, const std::string& au) {
    const auto index = static_cast<std::size_t>(std::find(aus.begin(), aus.end(), au) - aus.begin());
    double best = 0.0, bestWeight = -1.0;
    for (double t = 0.0; t <= recipe.duration(); t += 0.01) {
        const double w = auWeightsAt(recipe, aus, t).at(index);
        if (w > bestWeight) {
            bestWeight = w;
            best = t;
        }
    }
    return best;
}

class RenderTest : public VulkanTest {
  protected:
    static void SetUpTestSuite() {
        VulkanTest::SetUpTestSuite();
        SyntheticFaceOptions options;
        options.resolution = 48;
        face_ = std::make_unique<SyntheticFace>(makeSyntheticFace(options));
        std::vector<Positions> deltas;
        for (const Positions& s : face_->shapes) deltas.push_back(s - face_->neutral.positions);
        rig_ = std::make_unique<Rig>(identityRig(face_->neutral, face_->shapeNames, deltas));
        playback_ = std::make_unique<PlaybackRig>(buildPlaybackRig(*rig_));
    }
    static void TearDownTestSuite() {
        playback_.reset();
        rig_.reset();
        face_.reset();
        VulkanTest::TearDownTestSuite();
    }
    static const SyntheticFace& face() { return *face_; }
    static const Rig& rig() { return *rig_; }
    static const PlaybackRig& playback() { return *playback_; }

    // Points sampled on the synthetic face, bound to it (a point-cloud target).
    static Rig sampledCloud(std::size_t points, std::uint64_t seed) {
        std::vector<Positions> deltas;
        for (const Positions& s : face().shapes) deltas.push_back(s - face().neutral.positions);
        SampledRigOptions sampled;
        sampled.densePoints = points;
        sampled.seed = seed;
        return makeSampledRig(face().neutral, face().shapeNames, deltas, ictFacsTable(face().shapeNames), sampled);
    }

    static RendererOptions smallOptions() {
        RendererOptions options;
        options.width = kSize;
        options.height = kSize;
        return options;
    }

    // Plays frame t and renders it, waiting on the player through the renderer's semaphore (or, with
    // useSemaphore false, relying on the same-queue barrier); returns a copy of the pixels.
    static std::vector<std::uint8_t> renderAt(Player& player, OffscreenRenderer& renderer, const Camera& camera,
                                              double t, bool useSemaphore = true) {
        const vk::Semaphore ready = useSemaphore ? renderer.nextWaitSemaphore() : vk::Semaphore{};
        const PlayerFrame frame = player.submit(t, ready);
        const RenderTicket ticket =
            renderer.render(player.output(frame.slot).handle(), 0, player.format(), camera, ready);
        const std::span<const std::uint8_t> pixels = renderer.pixels(ticket);
        return {pixels.begin(), pixels.end()};
    }

  private:
    inline static std::unique_ptr<SyntheticFace> face_;
    inline static std::unique_ptr<Rig> rig_;
    inline static std::unique_ptr<PlaybackRig> playback_;
};

TEST_F(RenderTest, FaceFrameOfTheSyntheticFaceIsYUpLookingAlongZ) {
    const FaceFrame frame = faceFrameOf(rig());
    EXPECT_GT(frame.forward.dot(Eigen::Vector3d::UnitZ()), 0.95);
    EXPECT_GT(frame.up.dot(Eigen::Vector3d::UnitY()), 0.95);
    EXPECT_GT(frame.right.dot(Eigen::Vector3d::UnitX()), 0.95);
    EXPECT_EQ(frame.regionVertices, rig().target.vertexCount());
    const Bounds b = boundsOf(rig().target.positions);
    EXPECT_GT(frame.pointSpacing, 0.0);
    EXPECT_LT(frame.pointSpacing, 0.05 * b.diagonal());
    // A grid of 48 cells from chin to forehead: the spacing is about one cell.
    EXPECT_NEAR(frame.pointSpacing, b.extent().y() / 48.0, 0.3 * b.extent().y() / 48.0);
    EXPECT_NEAR(frame.halfExtents.y(), 0.5 * b.extent().y(), 0.05 * b.extent().y());
}

TEST_F(RenderTest, CameraProjectsTheFaceCentreToTheImageCentreAndUpToTheTop) {
    const FaceFrame frame = faceFrameOf(rig());
    const Camera camera = frameCamera(frame, CameraOptions{}, 1.0);
    const auto centre = camera.project(frame.center, kSize, kSize);
    ASSERT_TRUE(centre.has_value());
    EXPECT_NEAR(centre->x(), kSize / 2.0, 1e-6 * kSize);
    EXPECT_NEAR(centre->y(), kSize / 2.0, 1e-6 * kSize);
    const auto above = camera.project(frame.center + frame.halfExtents.y() * frame.up, kSize, kSize);
    ASSERT_TRUE(above.has_value());
    EXPECT_LT(above->y(), centre->y()); // rows top-down: up is at the top
    const auto left = camera.project(frame.center + frame.halfExtents.x() * frame.right, kSize, kSize);
    EXPECT_GT(left->x(), centre->x()); // the subject's left is on the image's right, as seen from the front
    EXPECT_FALSE(camera.project(camera.eye - 2.0 * (camera.target - camera.eye), kSize, kSize).has_value());
    EXPECT_THROW(frameCamera(frame, CameraOptions{}, 0.0), InvalidInput);
    CameraOptions wide;
    wide.verticalFovDegrees = 180.0;
    EXPECT_THROW(frameCamera(frame, wide, 1.0), InvalidInput);
}

TEST_F(RenderTest, NeutralFaceCoversTheFrameCentredOnTheBackground) {
    Player player(ctx(), playback());
    OffscreenRenderer renderer(ctx(), rig(), smallOptions());
    EXPECT_FALSE(renderer.drawsSplats());
    EXPECT_GT(renderer.indexCount(), 0u);
    EXPECT_GE(renderer.samples(), 1u);
    EXPECT_LE(renderer.samples(), 4u);
    const std::vector<std::uint8_t> pixels = renderAt(player, renderer, renderer.camera(), 0.0);
    ASSERT_EQ(pixels.size(), std::size_t{4} * kSize * kSize);
    // The corner is the background colour, sRGB-encoded as given.
    for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(pixels[static_cast<std::size_t>(c)],
                    255.0 * renderer.options().background[static_cast<std::size_t>(c)], 1.0);
    }
    EXPECT_EQ(pixels[3], 255);
    const Coverage cover = coverageOf(pixels, kSize, kSize);
    EXPECT_GT(cover.fraction, 0.15);
    EXPECT_LT(cover.fraction, 0.80);
    EXPECT_NEAR(cover.cx, 0.5, 0.08);
    EXPECT_NEAR(cover.cy, 0.5, 0.1);
}

TEST_F(RenderTest, SmileChangesTheMouthAndNotTheForehead) {
    Player player(ctx(), playback());
    const Recipe recipe = builtinRecipe("happiness");
    player.setRecipe(recipe);
    const double peak = peakTimeOf(recipe, playback().auNames, "AU12");
    ASSERT_GT(auWeightsAt(recipe, playback().auNames, peak)
                  .at(static_cast<std::size_t>(std::find(playback().auNames.begin(), playback().auNames.end(), "AU12") -
                                               playback().auNames.begin())),
              0.5);
    OffscreenRenderer renderer(ctx(), rig(), smallOptions());
    const Camera camera = renderer.camera();
    const std::vector<std::uint8_t> neutral = renderAt(player, renderer, camera, 0.0);
    const std::vector<std::uint8_t> smile = renderAt(player, renderer, camera, peak);

    const Mesh& mesh = face().neutral;
    std::vector<Eigen::Vector2d> mouth;
    for (const char* name :
         {"mouth_corner_right", "mouth_corner_left", "upper_lip_top_center", "lower_lip_bottom_center"}) {
        mouth.push_back(*camera.project(face().landmarks.positionOf(name, mesh), kSize, kSize));
    }
    // The forehead: the vertex above the eyes by 0.8 of the eyes-to-mouth distance.
    const Eigen::Vector3d eyes = 0.5 * (face().landmarks.positionOf("right_eye_inner", mesh) +
                                        face().landmarks.positionOf("left_eye_inner", mesh));
    const Eigen::Vector3d lips = 0.5 * (face().landmarks.positionOf("upper_lip_top_center", mesh) +
                                        face().landmarks.positionOf("lower_lip_bottom_center", mesh));
    const Eigen::Vector3d aim = eyes + Eigen::Vector3d(0.0, 0.8 * (eyes.y() - lips.y()), 0.0);
    Eigen::Index nearest = 0;
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v) {
        const double d = (mesh.positions.row(v).head<2>() - aim.head<2>().transpose()).norm();
        if (d < best) {
            best = d;
            nearest = v;
        }
    }
    const auto foreheadPixel = camera.project(mesh.positions.row(nearest).transpose(), kSize, kSize);
    ASSERT_TRUE(foreheadPixel.has_value());
    const Box mouthBox = boxAround(mouth, 0.3, 4.0, kSize);
    const Box foreheadBox = boxAround({*foreheadPixel}, 0.0, 0.06 * kSize, kSize);
    ASSERT_LT(foreheadBox.y1, mouthBox.y0); // the forehead is above the mouth in the image
    const double mouthChange = meanDifference(neutral, smile, mouthBox, kSize);
    const double foreheadChange = meanDifference(neutral, smile, foreheadBox, kSize);
    EXPECT_GT(mouthChange, 2.0) << "mean level change at the mouth";
    EXPECT_LT(foreheadChange, 0.1 * mouthChange) << "mean level change on the forehead";
    EXPECT_LT(foreheadChange, 0.5);
}

TEST_F(RenderTest, RendersAreBitIdenticalAcrossRunsAndSynchronisationPaths) {
    Player player(ctx(), playback());
    player.setRecipe(builtinRecipe("surprise"));
    OffscreenRenderer first(ctx(), rig(), smallOptions());
    const Camera camera = first.camera(CameraOptions{CameraView::ThreeQuarter});
    const std::vector<std::uint8_t> a = renderAt(player, first, camera, 0.8);
    const std::vector<std::uint8_t> b = renderAt(player, first, camera, 0.8, false);
    OffscreenRenderer second(ctx(), rig(), smallOptions());
    const std::vector<std::uint8_t> c = renderAt(player, second, camera, 0.8);
    EXPECT_TRUE(a == b) << "semaphore and barrier paths differ";
    EXPECT_TRUE(a == c) << "two renderers differ";
    const std::vector<std::uint8_t> other = renderAt(player, first, camera, 0.0);
    EXPECT_FALSE(a == other); // the expression is visible, so the comparisons above can fail
}

TEST_F(RenderTest, FramesInFlightKeepEachFramesPixelsUntilTheSlotIsReused) {
    PlayerOptions playerOptions;
    playerOptions.format = PlayerVertexFormat::PositionNormalFloat;
    Player player(ctx(), playback(), playerOptions);
    player.setRecipe(builtinRecipe("happiness"));
    RendererOptions options = smallOptions();
    options.framesInFlight = 2;
    OffscreenRenderer renderer(ctx(), rig(), options);
    const Camera camera = renderer.camera();
    // Reference images rendered one at a time.
    const std::vector<std::uint8_t> ref0 = renderAt(player, renderer, camera, 0.0);
    const std::vector<std::uint8_t> ref1 = renderAt(player, renderer, camera, 1.0);
    // Two renders in flight, read afterwards: each keeps its own frame.
    std::vector<RenderTicket> tickets;
    for (const double t : {0.0, 1.0}) {
        const vk::Semaphore ready = renderer.nextWaitSemaphore();
        const PlayerFrame frame = player.submit(t, ready);
        tickets.push_back(renderer.render(player.output(frame.slot).handle(), 0, player.format(), camera, ready));
    }
    const auto p0 = renderer.pixels(tickets[0]);
    const auto p1 = renderer.pixels(tickets[1]);
    EXPECT_TRUE(std::equal(p0.begin(), p0.end(), ref0.begin(), ref0.end()));
    EXPECT_TRUE(std::equal(p1.begin(), p1.end(), ref1.begin(), ref1.end()));
    const RenderTimes times = renderer.milliseconds(tickets[1]);
    EXPECT_GT(times.draw, 0.0);
    EXPECT_GT(times.readback, 0.0);
    // A third render reuses the first slot: its ticket is stale.
    const PlayerFrame frame = player.submit(0.5);
    renderer.render(player.output(frame.slot).handle(), 0, player.format(), camera);
    EXPECT_THROW(renderer.pixels(tickets[0]), InvalidInput);
    EXPECT_THROW(renderer.pixels(RenderTicket{}), InvalidInput);
    renderer.waitIdle();
}

TEST_F(RenderTest, EveryViewShowsTheFace) {
    Player player(ctx(), playback());
    OffscreenRenderer renderer(ctx(), rig(), smallOptions());
    double front = 0.0;
    for (const CameraView view : {CameraView::Front, CameraView::ThreeQuarter, CameraView::Profile}) {
        const std::vector<std::uint8_t> pixels = renderAt(player, renderer, renderer.camera(CameraOptions{view}), 0.0);
        const Coverage cover = coverageOf(pixels, kSize, kSize);
        if (view == CameraView::Front) front = cover.fraction;
        EXPECT_GT(cover.fraction, 0.04) << static_cast<int>(view);
        EXPECT_LT(cover.fraction, 0.85) << static_cast<int>(view);
        EXPECT_NEAR(cover.cy, 0.5, 0.15) << static_cast<int>(view);
    }
    CameraOptions turn;
    turn.view = CameraView::Turntable;
    turn.turntableDegrees = 20.0;
    const Coverage turned = coverageOf(renderAt(player, renderer, renderer.camera(turn), 0.0), kSize, kSize);
    EXPECT_GT(turned.fraction, 0.5 * front);
}

TEST_F(RenderTest, PointCloudTargetsAreDrawnAsSplats) {
    const Rig cloud = sampledCloud(60'000, 3);
    ASSERT_TRUE(cloud.target.isPointCloud());
    const PlaybackRig cloudPlayback = buildPlaybackRig(cloud);
    Player player(ctx(), cloudPlayback);
    OffscreenRenderer renderer(ctx(), cloud, smallOptions());
    EXPECT_TRUE(renderer.drawsSplats());
    EXPECT_EQ(renderer.indexCount(), 0u);
    EXPECT_GT(renderer.splatRadius(), 0.0);
    const std::vector<std::uint8_t> pixels = renderAt(player, renderer, renderer.camera(), 0.0);
    const Coverage cover = coverageOf(pixels, kSize, kSize);
    EXPECT_GT(cover.fraction, 0.15);
    EXPECT_LT(cover.fraction, 0.80);
    EXPECT_NEAR(cover.cx, 0.5, 0.08);
    // The same face drawn from its mesh covers about the same share.
    Player meshPlayer(ctx(), playback());
    OffscreenRenderer meshRenderer(ctx(), rig(), smallOptions());
    const Coverage meshCover = coverageOf(renderAt(meshPlayer, meshRenderer, meshRenderer.camera(), 0.0), kSize, kSize);
    EXPECT_NEAR(cover.fraction, meshCover.fraction, 0.25 * meshCover.fraction);
}

// Mean absolute RGB difference over the pixels either image covers, and the share of those covered by only one.
struct ImageComparison {
    double meanDifference = 0.0;
    double coverageMismatch = 0.0;
};

ImageComparison compareCovered(std::span<const std::uint8_t> a, std::span<const std::uint8_t> b) {
    double sum = 0.0;
    std::size_t both = 0, either = 0, one = 0;
    for (std::size_t i = 0; i < a.size(); i += 4) {
        const bool ca = isCovered(a, i), cb = isCovered(b, i);
        if (!ca && !cb) continue;
        ++either;
        if (ca != cb) {
            ++one;
            continue;
        }
        ++both;
        for (std::size_t c = 0; c < 3; ++c) sum += std::abs(int{a[i + c]} - int{b[i + c]});
    }
    return ImageComparison{both > 0 ? sum / (3.0 * static_cast<double>(both)) : 255.0,
                           either > 0 ? static_cast<double>(one) / static_cast<double>(either) : 1.0};
}

// Background pixels that at least 5 of their 8 neighbours cover: holes between splats.
std::size_t pinholes(std::span<const std::uint8_t> rgba, std::uint32_t w, std::uint32_t h) {
    const auto covered = [&](std::uint32_t x, std::uint32_t y) {
        return isCovered(rgba, 4 * (std::size_t{y} * w + x));
    };
    std::size_t holes = 0;
    for (std::uint32_t y = 1; y + 1 < h; ++y) {
        for (std::uint32_t x = 1; x + 1 < w; ++x) {
            if (covered(x, y)) continue;
            int around = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) around += (dx || dy) && covered(x + dx, y + dy) ? 1 : 0;
            holes += around >= 5 ? 1 : 0;
        }
    }
    return holes;
}

// The compute rasteriser draws what the graphics pipeline draws: the same coverage up to the silhouette (no MSAA
// there) and the same shading inside; bit-identical from render to render (the atomicMin keeps the nearest
// primitive whatever order the invocations run in), and through frames in flight.
TEST_F(RenderTest, ComputeRasterizerMatchesTheGraphicsPipeline) {
    ASSERT_TRUE(ctx().int64Atomics()) << "lavapipe has shaderBufferInt64Atomics; the headless Context enables it";
    const Rig cloud = sampledCloud(60'000, 3);
    const PlaybackRig cloudPlayback = buildPlaybackRig(cloud);
    struct Case {
        const char* name;
        const Rig& rig;
        const PlaybackRig& playback;
        double maxMeanDifference, maxCoverageMismatch;
    };
    // Measured at 256^2: mesh 0.53 levels apart, 1.5 % of the covered pixels covered by one only (the silhouette);
    // cloud 0.96 levels, 1.7 % (the holes between splats that the compute resolve fills). Both formats alike.
    for (const Case& c : {Case{"mesh", rig(), playback(), 2.0, 0.05}, Case{"cloud", cloud, cloudPlayback, 2.5, 0.05}}) {
        SCOPED_TRACE(c.name);
        for (const PlayerVertexFormat format :
             {PlayerVertexFormat::PositionNormalPacked, PlayerVertexFormat::PositionNormalFloat}) {
            PlayerOptions playerOptions;
            playerOptions.format = format;
            Player player(ctx(), c.playback, playerOptions);
            player.setRecipe(builtinRecipe("surprise"));
            RendererOptions options = smallOptions();
            options.rasterizer = Rasterizer::Graphics;
            OffscreenRenderer graphics(ctx(), c.rig, options);
            options.rasterizer = Rasterizer::Compute;
            OffscreenRenderer compute(ctx(), c.rig, options);
            ASSERT_EQ(graphics.rasterizer(), Rasterizer::Graphics);
            ASSERT_EQ(compute.rasterizer(), Rasterizer::Compute);
            const Camera camera = compute.camera(CameraOptions{CameraView::ThreeQuarter});
            const std::vector<std::uint8_t> g = renderAt(player, graphics, camera, 0.8);
            const std::vector<std::uint8_t> a = renderAt(player, compute, camera, 0.8);
            const ImageComparison cmp = compareCovered(a, g);
            EXPECT_LT(cmp.meanDifference, c.maxMeanDifference);
            EXPECT_LT(cmp.coverageMismatch, c.maxCoverageMismatch);
            const Coverage cover = coverageOf(a, kSize, kSize);
            EXPECT_GT(cover.fraction, 0.1);
            if (c.rig.target.isPointCloud()) {
                // The resolve fills holes of a pixel between splats: measured 7 pinholes left against 41.
                EXPECT_LT(3 * pinholes(a, kSize, kSize), pinholes(g, kSize, kSize));
            }
            EXPECT_TRUE(a == renderAt(player, compute, camera, 0.8, false)) << "barrier and semaphore paths differ";
            OffscreenRenderer again(ctx(), c.rig, options);
            EXPECT_TRUE(a == renderAt(player, again, camera, 0.8)) << "two compute renderers differ";
            const std::vector<std::uint8_t> neutral = renderAt(player, compute, camera, 0.0);
            EXPECT_FALSE(a == neutral); // the expression shows, so the equalities above can fail
            // Two renders in flight keep their own pixels.
            std::vector<RenderTicket> tickets;
            for (const double t : {0.8, 0.0}) {
                const vk::Semaphore ready = compute.nextWaitSemaphore();
                const PlayerFrame frame = player.submit(t, ready);
                tickets.push_back(
                    compute.render(player.output(frame.slot).handle(), 0, player.format(), camera, ready));
            }
            const auto p0 = compute.pixels(tickets[0]);
            const auto p1 = compute.pixels(tickets[1]);
            EXPECT_TRUE(std::equal(p0.begin(), p0.end(), a.begin(), a.end()));
            EXPECT_TRUE(std::equal(p1.begin(), p1.end(), neutral.begin(), neutral.end()));
            EXPECT_GT(compute.milliseconds(tickets[1]).draw, 0.0);
        }
    }
}

// Compact frames (8 bytes a vertex, compact_vertex.hpp) drawn by the compute rasteriser look as the packed ones do:
// their positions are microns off and their normals under a degree (measured at 256^2: mesh 0.15 levels of 255 apart
// on average, cloud 0.20; 0.01 % of the covered pixels covered by one only).
TEST_F(RenderTest, CompactFramesLookAsPackedOnes) {
    ASSERT_TRUE(ctx().int64Atomics());
    const Rig cloud = sampledCloud(60'000, 3);
    const PlaybackRig cloudPlayback = buildPlaybackRig(cloud);
    struct Case {
        const char* name;
        const Rig& rig;
        const PlaybackRig& playback;
    };
    for (const Case& c : {Case{"mesh", rig(), playback()}, Case{"cloud", cloud, cloudPlayback}}) {
        SCOPED_TRACE(c.name);
        Player packed(ctx(), c.playback);
        PlayerOptions compactOptions;
        compactOptions.format = PlayerVertexFormat::PositionNormalCompact;
        Player compact(ctx(), c.playback, compactOptions);
        for (Player* p : {&packed, &compact}) p->setRecipe(builtinRecipe("surprise"));
        RendererOptions options = smallOptions();
        options.rasterizer = Rasterizer::Compute;
        OffscreenRenderer packedRenderer(ctx(), c.rig, options);
        options.rasterizer = Rasterizer::Automatic;
        options.compactBox = compact.asset()->positionBox();
        OffscreenRenderer compactRenderer(ctx(), c.rig, options);
        EXPECT_EQ(compactRenderer.rasterizer(), Rasterizer::Compute) << "a compact box makes it the compute rasteriser";
        const Camera camera = packedRenderer.camera(CameraOptions{CameraView::ThreeQuarter});
        const std::vector<std::uint8_t> a = renderAt(packed, packedRenderer, camera, 0.8);
        const std::vector<std::uint8_t> b = renderAt(compact, compactRenderer, camera, 0.8);
        const ImageComparison cmp = compareCovered(b, a);
        EXPECT_LT(cmp.meanDifference, 0.4);
        EXPECT_LT(cmp.coverageMismatch, 0.002);
        EXPECT_GT(coverageOf(b, kSize, kSize).fraction, 0.1);
        EXPECT_FALSE(b == renderAt(compact, compactRenderer, camera, 0.0)); // the expression shows
        // The packed renderer refuses compact frames (no box); a compact box with the graphics pipeline is refused.
        const PlayerFrame frame = compact.submit(0.8);
        compact.wait(frame);
        EXPECT_THROW((void)packedRenderer.render(compact.output(frame.slot).handle(), 0, compact.format(), camera),
                     InvalidInput);
        const PlayerFrame packedFrame = packed.submit(0.8);
        packed.wait(packedFrame);
        EXPECT_THROW((void)compactRenderer.render(packed.output(packedFrame.slot).handle(), 0, packed.format(), camera),
                     InvalidInput)
            << "a renderer of compact frames draws those only";
        options.rasterizer = Rasterizer::Graphics;
        EXPECT_THROW(OffscreenRenderer(ctx(), c.rig, options), InvalidInput);
    }
}

TEST_F(RenderTest, AutomaticRasterizerDrawsDenseTargetsInComputeAndSmallMeshesWithGraphics) {
    OffscreenRenderer mesh(ctx(), rig(), smallOptions());
    EXPECT_EQ(mesh.rasterizer(), Rasterizer::Graphics);
    EXPECT_EQ(mesh.samples(), 4u);
    const Rig cloud = sampledCloud(kComputeRasterPoints, 1);
    EXPECT_EQ(OffscreenRenderer(ctx(), cloud, smallOptions()).rasterizer(), Rasterizer::Compute);
    RendererOptions graphics = smallOptions();
    graphics.rasterizer = Rasterizer::Graphics;
    EXPECT_EQ(OffscreenRenderer(ctx(), cloud, graphics).rasterizer(), Rasterizer::Graphics);
    // An image beyond one visibility binding (8 bytes a pixel) is refused before anything is allocated.
    RendererOptions huge = smallOptions();
    huge.rasterizer = Rasterizer::Compute;
    huge.width = 4608;
    huge.height = 4608;
    try {
        OffscreenRenderer refused(ctx(), rig(), huge);
        ADD_FAILURE() << "a 4608 x 4608 compute raster was accepted";
    } catch (const VulkanError& e) {
        EXPECT_NE(std::string(e.what()).find("21233664 asked for"), std::string::npos) << e.what();
    }
}

TEST_F(RenderTest, BadInputIsRefused) {
    Rig empty;
    EXPECT_THROW(OffscreenRenderer(ctx(), empty, smallOptions()), InvalidInput);
    Rig nan = rig();
    nan.target.positions(5, 1) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(OffscreenRenderer(ctx(), nan, smallOptions()), InvalidInput);
    RendererOptions options = smallOptions();
    options.width = 0;
    EXPECT_THROW(OffscreenRenderer(ctx(), rig(), options), InvalidInput);
    options = smallOptions();
    options.height = ctx().limits().maxImageDimension2D + 1;
    EXPECT_THROW(OffscreenRenderer(ctx(), rig(), options), InvalidInput);
    options = smallOptions();
    options.framesInFlight = 0;
    EXPECT_THROW(OffscreenRenderer(ctx(), rig(), options), InvalidInput);
    OffscreenRenderer renderer(ctx(), rig(), smallOptions());
    EXPECT_THROW(renderer.render(vk::Buffer{}, 0, PlayerVertexFormat::PositionNormalPacked, renderer.camera()),
                 InvalidInput);
    // Compact frames without the renderer's compact box: refused by name, never drawn as another format.
    const DeviceBuffer compact(ctx(), vk::DeviceSize{8} * rig().target.positions.rows());
    try {
        (void)renderer.render(compact.handle(), 0, PlayerVertexFormat::PositionNormalCompact, renderer.camera());
        ADD_FAILURE() << "a compact frame was drawn";
    } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("compactBox"), std::string::npos) << e.what();
    }
}

TEST_F(VulkanTest, IctIdentityRigIsFramedAndDrawn) {
    FACSMAP_REQUIRE_DATA(data);
    const std::filesystem::path ict = data / "ict-facekit";
    const Mesh full = readMesh(ict / "generic_neutral_mesh.obj");
    constexpr std::uint32_t kSkin = 11248; // face, head and neck (data README)
    Mesh skin;
    skin.positions = full.positions.topRows(kSkin);
    for (std::size_t f = 0; f < full.faces.size(); ++f) {
        const auto vs = full.faces[f];
        if (std::all_of(vs.begin(), vs.end(), [](std::uint32_t v) { return v < kSkin; })) skin.faces.add(vs);
    }
    std::vector<std::string> names;
    std::vector<Positions> deltas;
    for (const char* name : {"mouthSmile_L", "mouthSmile_R", "jawOpen", "eyeBlink_L", "eyeBlink_R"}) {
        names.emplace_back(name);
        deltas.push_back(readMesh(ict / "expressions" / (std::string(name) + ".obj")).positions.topRows(kSkin) -
                         skin.positions);
    }
    const Rig rig = identityRig(skin, names, deltas);
    const FaceFrame frame = faceFrameOf(rig);
    EXPECT_GT(frame.forward.dot(Eigen::Vector3d::UnitZ()), 0.9); // ICT: Y up, +Z out of the face
    EXPECT_GT(frame.up.dot(Eigen::Vector3d::UnitY()), 0.9);
    const PlaybackRig playback = buildPlaybackRig(rig);
    Player player(ctx(), playback);
    RendererOptions options;
    options.width = kSize;
    options.height = kSize;
    OffscreenRenderer renderer(ctx(), rig, options);
    const vk::Semaphore ready = renderer.nextWaitSemaphore();
    const PlayerFrame f = player.submit(0.0, ready);
    const RenderTicket ticket =
        renderer.render(player.output(f.slot).handle(), 0, player.format(), renderer.camera(), ready);
    const Coverage cover = coverageOf(renderer.pixels(ticket), kSize, kSize);
    EXPECT_GT(cover.fraction, 0.15);
    EXPECT_LT(cover.fraction, 0.85);
    EXPECT_NEAR(cover.cx, 0.5, 0.1);
}

} // namespace
} // namespace facsmap
