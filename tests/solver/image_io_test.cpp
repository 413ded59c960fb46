// Images: PNG round trip and atomic writes, the heat colour map, the bitmap font and contact sheets, the async
// writer, and the software rasteriser of the report figures.

#include "facsmap/imaging/async_png_writer.hpp"
#include "facsmap/imaging/colour_map.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/imaging/image_draw.hpp"
#include "facsmap/imaging/image_io.hpp"
#include "facsmap/imaging/software_raster.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>
#include <string>

namespace facsmap {
namespace {

namespace fs = std::filesystem;

fs::path scratchDir(const std::string& name) {
    const fs::path dir = fs::temp_directory_path() / ("facsmap_image_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

Image noiseImage(std::uint32_t w, std::uint32_t h, unsigned seed) {
    std::mt19937 rng(seed);
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(w) * h * 4);
    for (auto& b : bytes) {
        b = static_cast<std::uint8_t>(rng() & 0xFFU);
    }
    return Image(w, h, bytes);
}

std::size_t filesIn(const fs::path& dir) {
    std::size_t n = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) {
        ++n;
    }
    return n;
}

TEST(ImageIo, PngRoundTripIsExactIncludingAlpha) {
    const fs::path dir = scratchDir("roundtrip");
    const Image image = noiseImage(37, 19, 5); // odd sizes: no row padding assumptions
    writePng(dir / "noise.png", image);
    const Image back = readPng(dir / "noise.png");
    EXPECT_EQ(back.width(), 37U);
    EXPECT_EQ(back.height(), 19U);
    EXPECT_EQ(back, image);
    EXPECT_EQ(filesIn(dir), 1U); // no temporary left beside it
    fs::remove_all(dir);
}

TEST(ImageIo, EncodedBytesStartWithThePngSignatureAndDecode) {
    Image image(4, 3, Rgba8{10, 20, 30, 255});
    image.set(1, 2, Rgba8{200, 100, 50, 128});
    const std::vector<std::uint8_t> png = encodePng(image);
    ASSERT_GT(png.size(), 8U);
    EXPECT_EQ(png[0], 0x89);
    EXPECT_EQ(png[1], 'P');
    const Image back = decodePng(png, "memory");
    EXPECT_EQ(back.at(1, 2), (Rgba8{200, 100, 50, 128}));
    EXPECT_EQ(back.at(0, 0), (Rgba8{10, 20, 30, 255}));
}

TEST(ImageIo, FailedWriteLeavesTheOldFileAndNoTemporary) {
    const fs::path dir = scratchDir("atomic");
    const Image first(8, 8, Rgba8{1, 2, 3, 255});
    writePng(dir / "a.png", first);
    EXPECT_THROW(writePng(dir / "a.png", Image()), InvalidInput); // empty image: nothing written
    EXPECT_EQ(readPng(dir / "a.png"), first);
    EXPECT_THROW(writePng(dir / "missing_dir" / "b.png", first), IoError);
    EXPECT_FALSE(fs::exists(dir / "missing_dir"));
    EXPECT_EQ(filesIn(dir), 1U);
    fs::remove_all(dir);
}

TEST(ImageIo, ReadingRejectsNonPngAndTruncatedFiles) {
    const fs::path dir = scratchDir("bad");
    { std::ofstream(dir / "text.png") << "not a png at all"; }
    EXPECT_THROW(readPng(dir / "text.png"), IoError);
    std::vector<std::uint8_t> png = encodePng(noiseImage(16, 16, 1));
    png.resize(png.size() / 2);
    writePngBytes(dir / "half.png", png);
    try {
        (void)readPng(dir / "half.png");
        FAIL() << "a truncated PNG was accepted";
    } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find("half.png"), std::string::npos) << e.what();
    }
    EXPECT_THROW(readPng(dir / "absent.png"), IoError);
    fs::remove_all(dir);
}

TEST(ImageIo, ConstructorsCheckSizes) {
    EXPECT_THROW(Image(0, 4), InvalidInput);
    EXPECT_THROW(Image(40000, 1), InvalidInput);
    const std::vector<std::uint8_t> three(3);
    EXPECT_THROW(Image(1, 1, three), InvalidInput);
}

TEST(ImageIo, BlitAndFillClipAtTheBorders) {
    Image canvas(10, 10, Rgba8{0, 0, 0, 255});
    canvas.fillRect(-5, -5, 7, 7, Rgba8{255, 0, 0, 255});
    EXPECT_EQ(canvas.at(1, 1).r, 255);
    EXPECT_EQ(canvas.at(2, 2).r, 0);
    const Image tile(4, 4, Rgba8{0, 255, 0, 255});
    canvas.blit(tile, 8, 8);
    EXPECT_EQ(canvas.at(9, 9).g, 255);
    EXPECT_EQ(canvas.at(7, 7).g, 0);
    canvas.blit(tile, -3, 0);
    EXPECT_EQ(canvas.at(0, 3).g, 255);
    EXPECT_EQ(canvas.at(1, 3).g, 0);
}

TEST(ColourMap, LuminanceRisesMonotonicallyFromZeroToOne) {
    // Fine steps: never darker by more than 8-bit rounding of the channels can cause (0.5 a channel).
    double previous = -1.0;
    for (int i = 0; i <= 1000; ++i) {
        const double l = luminance(heatColour(i / 1000.0));
        EXPECT_GE(l, previous - 0.5) << "at t = " << i / 1000.0;
        previous = l;
    }
    // Steps of 1/50: strictly brighter every time.
    for (int i = 1; i <= 50; ++i) {
        EXPECT_GT(luminance(heatColour(i / 50.0)), luminance(heatColour((i - 1) / 50.0)) + 1.0) << "at step " << i;
    }
    EXPECT_GT(luminance(heatColour(1.0)) - luminance(heatColour(0.0)), 150.0);
}

TEST(ColourMap, ClampsAndScales) {
    EXPECT_EQ(heatColour(-3.0), heatColour(0.0));
    EXPECT_EQ(heatColour(7.0), heatColour(1.0));
    EXPECT_EQ(heatColour(std::nan("")), heatColour(0.0));
    EXPECT_EQ(heatColourOf(2.0, 4.0), heatColour(0.5));
    EXPECT_EQ(heatColourOf(2.0, 0.0), heatColour(1.0));
    EXPECT_EQ(heatColour(0.0), (Rgba8{68, 1, 84, 255})); // viridis ends
    EXPECT_EQ(heatColour(1.0), (Rgba8{253, 231, 37, 255}));
}

TEST(ImageDraw, TextDrawsGlyphPixelsWhereTheFontSaysSo) {
    Image canvas(40, 10, Rgba8{255, 255, 255, 255});
    drawText(canvas, 1, 1, "AU1", Rgba8{0, 0, 0, 255}, 1);
    // 'A' top row is .XXX. : column 0 empty, columns 1..3 set.
    EXPECT_EQ(canvas.at(1, 1).r, 255);
    EXPECT_EQ(canvas.at(2, 1).r, 0);
    EXPECT_EQ(canvas.at(4, 1).r, 0);
    EXPECT_EQ(canvas.at(5, 1).r, 255);
    // 'A' middle row (row 3) is XXXXX.
    for (int x = 1; x <= 5; ++x) {
        EXPECT_EQ(canvas.at(static_cast<std::uint32_t>(x), 4).r, 0);
    }
    EXPECT_EQ(textWidth("AU1", 2), 34U);
    // Lower-case unit letters have glyphs of their own; other lower case falls back to upper case.
    Image unitM(6, 8, Rgba8{255, 255, 255, 255});
    Image upperM(6, 8, Rgba8{255, 255, 255, 255});
    drawText(unitM, 0, 0, "m", Rgba8{0, 0, 0, 255});
    drawText(upperM, 0, 0, "M", Rgba8{0, 0, 0, 255});
    EXPECT_NE(unitM, upperM);
    Image lowerZ(6, 8, Rgba8{255, 255, 255, 255});
    Image upperZ(6, 8, Rgba8{255, 255, 255, 255});
    drawText(lowerZ, 0, 0, "z", Rgba8{0, 0, 0, 255});
    drawText(upperZ, 0, 0, "Z", Rgba8{0, 0, 0, 255});
    EXPECT_EQ(lowerZ, upperZ);
    EXPECT_TRUE(fontHasGlyph('z'));
    EXPECT_FALSE(fontHasGlyph('~'));
}

TEST(ImageDraw, ContactSheetLaysTilesOutRowByRow) {
    std::vector<Image> tiles;
    std::vector<std::string> labels;
    for (int k = 0; k < 5; ++k) {
        tiles.emplace_back(20, 10, Rgba8{static_cast<std::uint8_t>(40 * k), 0, 0, 255});
        labels.push_back("AU" + std::to_string(k));
    }
    ContactSheetOptions options;
    options.columns = 3;
    options.padding = 2;
    options.labelScale = 1;
    const Image sheet = contactSheet(tiles, labels, options);
    EXPECT_EQ(sheet.width(), 3U * 22U + 2U);
    EXPECT_EQ(sheet.height(), 2U * (10U + 7U + 2U + 2U) + 2U);
    EXPECT_EQ(sheet.at(2 + 5, 2 + 5).r, 0);                          // tile 0
    EXPECT_EQ(sheet.at(2 + 22 + 5, 2 + 5).r, 40);                    // tile 1
    EXPECT_EQ(sheet.at(2 + 22 + 5, 2 + 21 + 5).r, 160);              // tile 4: second row, second column
    EXPECT_EQ(sheet.at(2 + 44 + 5, 2 + 21 + 5), options.background); // no sixth tile
    EXPECT_THROW(contactSheet(tiles, std::span<const std::string>(labels).first(2)), InvalidInput);
    EXPECT_THROW(contactSheet({}, {}), InvalidInput);
}

TEST(AsyncPngWriter, WritesEveryQueuedImage) {
    const fs::path dir = scratchDir("async");
    {
        AsyncPngWriter writer(2, 2);
        for (unsigned k = 0; k < 9; ++k) {
            writer.write(dir / ("f" + std::to_string(k) + ".png"), noiseImage(16, 8, k));
        }
        writer.finish();
        EXPECT_EQ(writer.written(), 9U);
    }
    EXPECT_EQ(filesIn(dir), 9U);
    EXPECT_EQ(readPng(dir / "f4.png"), noiseImage(16, 8, 4));
    fs::remove_all(dir);
}

TEST(AsyncPngWriter, AnErrorSurfacesOnALaterCallAndLeavesNoPartialFile) {
    const fs::path dir = scratchDir("async_error");
    AsyncPngWriter writer(1, 1);
    writer.write(dir / "nowhere" / "a.png", noiseImage(8, 8, 1)); // directory missing: the worker fails
    bool thrown = false;
    try {
        for (int k = 0; k < 100 && !thrown; ++k) {
            writer.write(dir / ("b" + std::to_string(k) + ".png"), noiseImage(8, 8, 2));
        }
        writer.finish();
    } catch (const IoError& e) {
        thrown = true;
        EXPECT_NE(std::string(e.what()).find("a.png"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(thrown);
    EXPECT_THROW(writer.finish(), IoError); // the outcome stays
    for (const auto& e : fs::directory_iterator(dir)) {
        EXPECT_EQ(e.path().extension(), ".png") << e.path(); // no temporaries
    }
    fs::remove_all(dir);
}

TEST(AsyncPngWriter, RejectsBadSettingsAndWritesAfterFinish) {
    EXPECT_THROW(AsyncPngWriter(0, 1), InvalidInput);
    EXPECT_THROW(AsyncPngWriter(1, 0), InvalidInput);
    AsyncPngWriter writer;
    writer.finish();
    EXPECT_THROW(writer.write("x.png", Image(1, 1)), InvalidInput);
}

TEST(SoftwareRaster, NearerTriangleWinsAndColoursInterpolate) {
    // Two overlapping squares (two triangles each) facing +Z: red at z = 0, green at z = 1 (nearer the viewer).
    Positions p(8, 3);
    p << -1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0, //
        -0.5, -0.5, 1, 0.5, -0.5, 1, 0.5, 0.5, 1, -0.5, 0.5, 1;
    const std::vector<Triangle> tris = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}};
    std::vector<Rgba8> colours(8, Rgba8{255, 0, 0, 255});
    for (int i = 4; i < 8; ++i) {
        colours[static_cast<std::size_t>(i)] = Rgba8{0, 255, 0, 255};
    }
    const OrthographicCamera camera = frameOrthographic(p, {}, viewRotation(0.0), 64, 64, 0.0);
    const RasterImage r = rasterize(p, tris, colours, camera, Rgba8{0, 0, 255, 255});
    EXPECT_GT(r.image.at(32, 32).g, 100); // the centre: the nearer, green square
    EXPECT_EQ(r.image.at(32, 32).r, 0);
    EXPECT_GT(r.image.at(4, 32).r, 100); // left edge: only red
    EXPECT_EQ(r.image.at(4, 32).g, 0);
    EXPECT_TRUE(visibleIn(r, camera, Eigen::Vector3d(0, 0, 1), 1e-3));
    EXPECT_FALSE(visibleIn(r, camera, Eigen::Vector3d(0, 0, 0), 1e-3)); // hidden behind green
    // Seen from behind (yaw 180), red is in front everywhere.
    const OrthographicCamera back = frameOrthographic(p, {}, viewRotation(180.0), 64, 64, 0.0);
    const RasterImage rb = rasterize(p, tris, colours, back, Rgba8{0, 0, 255, 255});
    EXPECT_GT(rb.image.at(32, 32).r, 50);
    EXPECT_EQ(rb.image.at(32, 32).g, 0);
    EXPECT_THROW(rasterize(p, tris, std::span<const Rgba8>(colours).first(3), camera, Rgba8{}), InvalidInput);
}

TEST(SoftwareRaster, YawTurnsTheViewerTowardsPlusX) {
    // A point on +X is nearer a viewer turned +90 degrees than one on -X.
    const OrthographicCamera cam = [] {
        Positions p(2, 3);
        p << 1, 0, 0, -1, 0, 0;
        return frameOrthographic(p, {}, viewRotation(90.0), 32, 32);
    }();
    EXPECT_GT(cam.project(Eigen::Vector3d(1, 0, 0)).z(), cam.project(Eigen::Vector3d(-1, 0, 0)).z());
}

} // namespace
} // namespace facsmap
