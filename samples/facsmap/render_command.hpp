#pragma once
// `facsmap render` as functions, so `facsmap batch` renders in the same process.

#include <cstdint>
#include <string>

namespace facsmap::cli {

struct RenderArgs {
    std::string rig;
    std::string recipe;
    /// "jawOpen=0.8,mouthSmile_L=0.4" (AU or source shape names): one still frame with these weights, no recipe.
    std::string weights;
    std::string out;
    std::string size;
    std::string view = "front";
    double fps = 30.0;
    double turntableDegrees = 360.0;
    std::string background = "26,28,33";
    std::string landmarks;
    std::uint32_t samples = 4;
    std::uint32_t columns = 0;
    bool mp4 = false;
    bool peak = false;
    double at = -1.0;
    bool contactSheet = false;
    std::string framing = "face";
    /// auto, graphics or compute (RendererOptions::rasterizer).
    std::string rasterizer = "auto";
    /// packed or compact (PlayerOptions::format).
    std::string vertexFormat = "packed";
    /// No "wrote ..." lines on stdout (the demo renders into its staging folder and says where things are itself).
    bool quiet = false;
};

/// Renders args.recipe on args.rig into args.out/frame_*.png (staged: --out changes only when every frame is written).
void renderAnimation(const RenderArgs& args);
/// Renders one tile per recipe of args.recipe (comma-separated; empty: the neutral and every AU at its peak) into
/// args.out/contact_sheet.png (written atomically).
void renderContactSheet(const RenderArgs& args);
/// The ffmpeg on PATH, or an empty path.
std::string ffmpegOnPath();

} // namespace facsmap::cli
