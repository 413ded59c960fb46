// facsmap bench landmarks: `facsmap landmarks` (registration/landmark_search.hpp) with the ICT-FaceKit face as the
// template on targets in a random pose with no landmark file: a random ICT identity's skin subdivided to at least 50k
// vertices, its front's 50,000 vertices (the 50k-vertex mesh, a scan without the back of the head), the same
// identity as a 1M-point cloud (200k with --quick), and the Lee Perry-Smith head scan. Figures: end-to-end seconds, the
// pose search's and the refinement's, and the found landmarks' median and worst error (cm on a face scaled to 12 cm eye
// to chin) against the truth (the identity's own landmark vertices; the head's hand labels in data/landmarks).

#include "bench_dense_target.hpp"
#include "bench_registry.hpp"

#include "facsmap/core/vertex_region.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/fixtures/surface_samples.hpp"
#include "facsmap/registration/landmark_search.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <numeric>
#include <random>

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

struct Case {
    std::string name;
    Mesh target;
    std::map<std::string, Eigen::Vector3d> truth;
};

// Median and worst distance of the found landmarks from the truth, scaled to a 12 cm eye-to-chin face.
std::pair<double, double> errors(const LandmarkSearchResult& r, const std::map<std::string, Eigen::Vector3d>& truth) {
    const Eigen::Vector3d eyes = 0.5 * (truth.at("left_eye_outer") + truth.at("right_eye_outer"));
    const double scale = 12.0 / (eyes - truth.at("chin")).norm();
    std::vector<double> e;
    for (const FoundLandmark& f : r.landmarks) {
        const auto t = truth.find(f.name);
        if (t != truth.end()) e.push_back(scale * (f.position - t->second).norm());
    }
    std::sort(e.begin(), e.end());
    return {e.empty() ? 0.0 : e[e.size() / 2], e.empty() ? 0.0 : e.back()};
}

Mesh posed(const Mesh& m, const Eigen::Matrix3d& rotation, double scale) {
    Mesh out = m;
    out.normals = Positions();
    out.positions = (scale * (m.positions * rotation.transpose())).eval();
    return out;
}

} // namespace

void benchLandmarks(BenchEnv& env) {
    if (!env.dataDir) {
        std::cerr << "bench landmarks: no data directory (set FACSMAP_DATA or pass --data); skipped\n";
        return;
    }
    const fs::path ict = *env.dataDir / "ict-facekit";
    const fs::path marks = fs::path(FACSMAP_SOURCE_DIR) / "data" / "landmarks";
    const Mesh neutral = readMesh(ict / "generic_neutral_mesh.obj");
    const Landmarks landmarks = readLandmarks(marks / "ict_neutral.json");
    Mesh identity = neutral;
    std::mt19937 rng(7);
    std::normal_distribution<double> weight(0.0, 1.0);
    for (int k = 0; k < 10; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "identity%03d.obj", k);
        identity.positions += weight(rng) * (readMesh(ict / "identities" / name).positions - neutral.positions);
    }
    const Mesh skin = cutToVertices(identity, parseVertexRanges("0-11247", identity.vertexCount())).mesh;
    const Eigen::Matrix3d rotation =
        Eigen::AngleAxisd(2.3, Eigen::Vector3d(0.2, -0.7, 0.4).normalized()).toRotationMatrix();
    const Mesh skinMm = posed(skin, rotation, 10.0);

    std::vector<Case> cases;
    {
        // The subdivision with the fewest divisions that reaches 50k vertices; its corners are the skin's vertices.
        Case c;
        for (int divisions = 2;; ++divisions) {
            c.target = makeSubdividedRig(skinMm, {}, {}, {}, divisions).target;
            if (c.target.vertexCount() >= 50000 || divisions == 8) break;
        }
        c.name = "ict-mesh-" + std::to_string(c.target.vertexCount() / 1000) + "k";
        for (const auto& [name, l] : landmarks.byName) c.truth[name] = skinMm.positions.row(*l.vertex).transpose();
        cases.push_back(std::move(c));
    }
    {
        // The 50k-vertex mesh: the subdivided head's front, as a face scan that has no back of the head (the
        // 50,000 vertices farthest forward; its landmarks are all on it).
        const Mesh& head = cases.front().target;
        const Eigen::Vector3d forward = rotation * Eigen::Vector3d::UnitZ();
        std::vector<std::uint32_t> order(head.vertexCount());
        std::iota(order.begin(), order.end(), 0u);
        const std::size_t keep = std::min<std::size_t>(50000, order.size());
        std::nth_element(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(keep - 1), order.end(),
                         [&](std::uint32_t a, std::uint32_t b) {
                             const double pa = head.positions.row(a).dot(forward.transpose());
                             const double pb = head.positions.row(b).dot(forward.transpose());
                             return pa != pb ? pa > pb : a < b;
                         });
        order.resize(keep);
        std::sort(order.begin(), order.end());
        Case c;
        c.target = cutToVertices(head, order).mesh;
        c.name = "ict-front-" + std::to_string(c.target.vertexCount() / 1000) + "k";
        c.truth = cases.front().truth;
        cases.push_back(std::move(c));
    }
    {
        Case c;
        c.target = sampleSurface(skinMm, env.quick ? 200000 : 1000000, 3);
        c.name = env.quick ? "ict-cloud-200k" : "ict-cloud-1M";
        c.truth = cases.front().truth;
        cases.push_back(std::move(c));
    }
    const fs::path head = *env.dataDir / "lee-perry-smith-head" / "head.OBJ";
    if (fs::is_regular_file(head)) {
        Case c;
        c.name = "lee-perry-smith";
        c.target = posed(readMesh(head), rotation, 1.0);
        const Landmarks labels = readLandmarks(marks / "lee_perry_smith_head.json");
        for (const auto& [name, l] : labels.byName) c.truth[name] = labels.positionOf(name, c.target);
        cases.push_back(std::move(c));
    }
    LandmarkSearchOptions options;
    options.region = parseVertexRanges("0-9408", neutral.vertexCount());
    const std::string device = "cpu";
    for (const Case& c : cases) {
        LandmarkSearchResult last;
        MeasureOptions m;
        m.repetitions = 1;
        m.fixedIterations = 1; // seconds of work
        const Timing t = measure(
            "landmarks/" + c.name,
            [&](benchmark::State& state) {
                for (auto _ : state) last = findLandmarks(neutral, landmarks, c.target, options);
            },
            m);
        const auto [median, worst] = errors(last, c.truth);
        env.report.add({"landmarks", c.name, "end_to_end_s", t.median, "s", device});
        env.report.add({"landmarks", c.name, "search_s", last.secondsSearch, "s", device});
        env.report.add({"landmarks", c.name, "refine_s", last.secondsRefine, "s", device});
        env.report.add({"landmarks", c.name, "poses_scored", static_cast<double>(last.hypotheses), "1", device});
        env.report.add({"landmarks", c.name, "coverage", last.coverage, "1", device});
        env.report.add({"landmarks", c.name, "median_error_cm", median, "cm", device});
        env.report.add({"landmarks", c.name, "worst_error_cm", worst, "cm", device});
        env.report.add(
            {"landmarks", c.name, "target_points", static_cast<double>(c.target.vertexCount()), "1", device});
    }
}

} // namespace facsmap::cli
